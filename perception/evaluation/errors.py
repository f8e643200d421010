"""Errors raised for unusable evaluation input."""


class EvaluationError(ValueError):
    """Inputs that cannot be scored; the message names the bad file or array."""
