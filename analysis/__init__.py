"""IMU-based knee flexion/extension: a reproduction of McGrath, Fineman & Stirling (2018).

All logic of the compendium lives in this package; the notebooks only call it.
Modules are small and named for what they do; see ``docs/architecture.md``.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
