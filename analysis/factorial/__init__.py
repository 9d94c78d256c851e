"""The designed factorial study of the PCA method's error (paper sec. 4.2-4.3, "follow-on
factorial studies could explore error dependence over a wider parameter space").

``design`` reads ``params/factorial.yaml`` and lays out the cells; ``cell`` simulates one
cell's trial in memory with the cohort generator and keeps summaries only; ``engine`` runs the
cells on Dask (a LocalCluster or an existing scheduler) into a resumable Parquet dataset;
``analysis`` fits the ANOVA and the paper's mixed-model form and builds the error surfaces.
Command line: ``python -m analysis.factorial``.
"""

__all__ = []
