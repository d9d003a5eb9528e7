"""The second paper (IVC): wireframe plane hypotheses ranked by 2D grasp cues, and their grasps."""
