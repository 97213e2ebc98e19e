"""Error types shared by every stage.

`InputError` is what a user can fix (bad file, bad column, bad parameter); the CLI turns it
into a one-line message and exit status 2. `NotFittedError`: an estimator used before
``fit``. Anything else is an internal failure (exit 1).
"""

from __future__ import annotations

__all__ = ["InputError", "ParameterError", "NotFittedError"]


class InputError(ValueError):
    """Bad user input: a file, a row, a column or an option that cannot be used.

    The message is one line and names the file and the row or column where known.
    """


class ParameterError(InputError):
    """A parameter value that is out of its valid range; the message names the parameter.

    Parameters
    ----------
    name : str
        Name of the offending parameter (as the user wrote it, e.g. ``"RigParams.mass_kg"``).
    message : str
        What was expected.
    """

    def __init__(self, name: str, message: str) -> None:
        self.name = name
        super().__init__(f"{name}: {message}")


class NotFittedError(InputError, AttributeError):
    """An estimator asked to predict (or for a fitted value) before ``fit`` was called."""
