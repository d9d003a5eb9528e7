"""The second paper (Bohg et al., IVC): figure-ground segmentation, Canny contours, DTW stereo
contour matching into a 3D wireframe, shape-context grasp-point probabilities (SVM), and plane
hypotheses by seeded RANSAC ranked by their support, turned into grasps."""
