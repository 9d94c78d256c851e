"""The ingest stage's logic (sections 3.2-3.3): detectors, one trial, the tidy per-trial file."""

__all__ = []
