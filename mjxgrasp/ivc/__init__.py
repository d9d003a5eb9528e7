"""The second paper (IVC): segmentation, contours, DTW stereo matching, wireframe, grasp cues and planes."""
