"""The second paper (IVC): wireframe plane hypotheses ranked by 2D grasping cues, and their grasps."""
