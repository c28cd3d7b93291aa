"""The exceptions of ``spots``. The compiled module raises these too."""

from __future__ import annotations

__all__ = ["BackendError", "ReasonerError", "SceneError", "SpotsError"]


class SpotsError(Exception):
    """Base class of every error that ``spots`` raises on purpose.

    Raised as itself for runtime failures that are neither the backend's nor the
    reasoner's (and for an internal error: a Rust panic never crosses into Python).
    """


class SceneError(SpotsError, ValueError):
    """Bad input: a scene, a query or an argument that cannot be used.

    ``field`` names the offending field (``objects[2].geometry.size``) or argument
    (``threads``); ``file`` the scene file, when the scene came from one; ``argument`` the
    Python call and argument the field came from, when the scene was built in Python
    (``Scene.add_object('table', geometry=...)``).
    """

    message: str
    field: str | None
    file: str | None
    argument: str | None

    def __init__(
        self,
        message: str,
        *,
        field: str | None = None,
        file: str | None = None,
        argument: str | None = None,
    ):
        self.message = message
        self.field = field
        self.file = file
        self.argument = argument
        where = ""
        if file:
            where += f"{file}: "
        if argument:
            where += f"{argument}: "
        if field:
            where += f"{field}: "
        super().__init__(where + message)

    def with_argument(self, argument: str) -> SceneError:
        """The same error, saying which Python call and argument it came from."""
        return SceneError(self.message, field=self.field, file=self.file, argument=argument)

    def __reduce__(self) -> tuple[object, ...]:
        # Keyword-only fields: pickle (multiprocessing) needs to be told how to rebuild.
        return (_rebuild_scene_error, (self.message, self.field, self.file, self.argument))


def _rebuild_scene_error(
    message: str, field: str | None, file: str | None, argument: str | None = None
) -> SceneError:
    return SceneError(message, field=field, file=file, argument=argument)


class BackendError(SpotsError, RuntimeError):
    """The physics backend failed while simulating."""


class ReasonerError(SpotsError, RuntimeError):
    """The reasoner could not rank the receptacles (e.g. its model is not installed)."""


def check_int(name: str, value: object, lo: int, hi: int | None = None) -> int | None:
    """``value`` as an int in ``[lo, hi]`` (``None`` passes), or a :class:`SceneError`
    naming the argument: checked in Python before any native call."""
    if value is None:
        return None
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SceneError(f"expected an integer, got {type(value).__name__}", field=name)
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        bound = f"from {lo} to {hi}" if hi is not None else f"at least {lo}"
        raise SceneError(f"must be {bound}, got {v}", field=name)
    return v


def check_bool(name: str, value: object) -> bool | None:
    """``value`` as a bool (``None`` passes), or a :class:`SceneError` naming the argument:
    ``1`` or ``"yes"`` is refused rather than read as true."""
    if value is None or isinstance(value, bool):
        return value
    raise SceneError(f"expected True or False, got {type(value).__name__}", field=name)
