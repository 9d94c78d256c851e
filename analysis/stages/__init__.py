"""One module per stage notebook: what the notebook calls (``notebooks/NN_<stage>.ipynb``)."""

__all__ = []
