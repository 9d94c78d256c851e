"""The absolute angle's zero: evidence on the windows of its motion and the datums auto, static
and paper (docs/motion.md)."""

from analysis.exports import lazy_exports

__exports__ = {
    "DATUMS": "resolve",
    "DatumEvidence": "evidence",
    "DatumInputs": "resolve",
    "StandingReference": "resolve",
    "DatumResult": "resolve",
    "apply_datum": "resolve",
    "auto_datum": "resolve",
    "paper_datum": "resolve",
    "resolve_datums": "resolve",
    "static_datum": "resolve",
}
__all__ = sorted(__exports__)
__getattr__, __dir__ = lazy_exports(__name__, __exports__)
