"""The OpenSim truth (section 3.3): runtime, the project's model, scaling, IK, and the manifest-driven stage."""

__all__ = []
