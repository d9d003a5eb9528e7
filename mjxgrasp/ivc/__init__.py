"""The second paper (IVC): contours, stereo matching, shape context, grasp-point SVM, planes."""
