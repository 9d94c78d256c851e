"""File formats through their reference libraries (ezc3d, h5py) and the data manifest.

Of the rest of ``analysis`` this package imports only what sits below it in the layer order
(docs/architecture.md): :mod:`analysis.errors`, :mod:`analysis.files` (the atomic writer, the
input-file checks), :mod:`analysis.params` (a column map read and checked against its
schema) and, of the method, :mod:`analysis.core.sensors` (the ``ImuSeries`` record every IMU
reader returns, the handedness check of unnamed axes, the Vicon time of an Opal timestamp);
tests/test_architecture.py checks it."""

__all__ = []
