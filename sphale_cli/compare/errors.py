"""What a comparison raises where a run, its reference or a threshold cannot be compared."""


class CompareError(ValueError):
    """The message names what cannot be compared and why."""
