"""mjxgrasp: early reactive grasping from stereo primitives, executed in parallel in MuJoCo MJX."""

__version__ = "0.1.0"
