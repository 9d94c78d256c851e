"""The paper's statistics (section 3.5): Bland-Altman agreement and the random-intercept mixed model."""

__all__ = []
