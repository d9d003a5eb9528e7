"""The pipelines: the one place where names become objects, once, and the stages are ordered.

  erg     the first paper (Kraft et al.): scene -> stereo primitives -> relations -> EGAs ->
          grasps executed in physics -> Tables I and II (and the full-run archive)
  ivc     the second paper (Bohg et al.): stereo images -> contours -> wireframe -> grasp
          points -> ranked planes -> grasps
  reflex  ERG's reactive loop: perceive, rank, grasp, learn, until the table is clear

The stages below (`mjxgrasp.scene`, `erg`, `sim`, `vision`, `ivc`, `reflex`, `report`) never
import this package (tests/test_layers.py)."""
