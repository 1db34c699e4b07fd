"""gripper-twin: digital twin of a NiTi / magnetoactive-elastomer bi-layer soft gripper."""
__version__ = "0.1.0"
