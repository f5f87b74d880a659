"""Exception types shared by the library and the CLI.

Every error raised on bad user input derives from :class:`RobolearnError`
(itself a ``ValueError``), so the CLI can turn it into one ``error: ...`` line
and exit status 2, while library users can catch one type. Each class also
subclasses the built-in a Python user would catch: :class:`MissingFileError` is a
``FileNotFoundError``, :class:`ArgumentTypeError` a ``TypeError``.
"""

from __future__ import annotations

__all__ = [
    "ArgumentTypeError", "DataFormatError", "MissingFileError", "MissingModelError", "ModelError",
    "NotFittedError", "ParameterError", "RobolearnError", "SimulationError",
]


class RobolearnError(ValueError):
    """Base class of all input and configuration errors."""


class DataFormatError(RobolearnError):
    """A data file is malformed; the message names the file and the position."""

    def __init__(
        self,
        path: object,
        message: str,
        *,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        self.path = str(path)
        self.line = line
        self.column = column
        where = self.path
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column}"
        super().__init__(f"{where}: {message}")


class ParameterError(RobolearnError):
    """An invalid hyper-parameter or argument; the message names it."""

    def __init__(self, name: str, message: str) -> None:
        self.name = name
        self.message = message  # without the name, to re-raise under another one
        super().__init__(f"{name}: {message}")


class ModelError(RobolearnError):
    """A model file is missing, malformed or does not fit the data."""


class SimulationError(RobolearnError):
    """The physics diverged or produced non-finite values."""


class NotFittedError(RobolearnError, AttributeError):
    """An estimator was asked to predict (or score) before ``fit``.

    The estimators raise a subclass that is also scikit-learn's ``NotFittedError``.
    """


class MissingFileError(DataFormatError, FileNotFoundError):
    """An input file that does not exist (also a ``FileNotFoundError``)."""

    def __init__(self, path: object, message: str = "file not found") -> None:
        DataFormatError.__init__(self, path, message)
        self.filename = str(path)
        self.errno = 2  # ENOENT
        self.strerror = message

    def __str__(self) -> str:  # ValueError's message, not OSError's "[Errno 2] ..."
        return str(self.args[0])


class MissingModelError(ModelError, FileNotFoundError):
    """A model file that does not exist (a :class:`ModelError` and a ``FileNotFoundError``)."""

    def __init__(self, path: object, message: str) -> None:
        ModelError.__init__(self, f"{path}: {message}")
        self.filename = str(path)
        self.errno = 2  # ENOENT
        self.strerror = message

    def __str__(self) -> str:
        return str(self.args[0])


class ArgumentTypeError(ParameterError, TypeError):
    """An argument of the wrong type (also a ``TypeError``); the message names it."""
