"""The sign of the flexion axis: one function per truth-free rule and the decision over them
(docs/sign-rule.md)."""

from analysis.exports import lazy_exports

__exports__ = {
    "SignDecision": "decide",
    "SignEvidence": "rules",
    "SignOutcome": "decide",
    "SignThresholds": "decide",
    "collect_sign_evidence": "decide",
    "decide_sign": "decide",
    "flexion_sign": "decide",
}
__all__ = sorted(__exports__)
__getattr__, __dir__ = lazy_exports(__name__, __exports__)
