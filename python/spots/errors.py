"""The exceptions of ``spots``. The compiled module raises these too."""

from __future__ import annotations

__all__ = [
    "BackendError",
    "ReasonerError",
    "SceneError",
    "ServerError",
    "ServerSceneError",
    "SpotsError",
]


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


class ServerError(SpotsError):
    """An error answer of a ``spots-cli serve`` server (:class:`spots.Client`).

    ``status`` is the HTTP status (400, 401, 403, 404, 405, 409, 410, 413, 415, 421, 422,
    429, 500; for a proposal that failed on the server, the status its ``code`` has in
    docs/serve.md), ``code`` the server's error code (``bad_input``, ``unauthorized``,
    ``forbidden``, ``not_found``, ``conflict``, ``gone``, ``no_stable_pose``, ``too_large``,
    ``rejected``, ``busy``, ``runtime``, ...), ``field`` the JSON path of the
    offending value (``scene.objects[2].geometry.size``) or ``None``, ``message`` the
    server's text, and ``retry_after`` the seconds a 429's ``Retry-After`` asks to wait.
    A 400 (``bad_input``) is raised as :class:`ServerSceneError`, which is also a
    :class:`SceneError`.
    """

    status: int
    code: str
    field: str | None
    message: str
    retry_after: float | None

    def __init__(
        self,
        message: str,
        *,
        status: int,
        code: str,
        field: str | None = None,
        retry_after: float | None = None,
    ):
        self.message = message
        self.status = status
        self.code = code
        self.field = field
        self.retry_after = retry_after
        # The server's message may already start with the field.
        named = field and not message.startswith(f"{field}: ")
        where = f"{field}: " if named else ""
        Exception.__init__(self, f"HTTP {status} {code}: {where}{message}")

    def __reduce__(self) -> tuple[object, ...]:
        return (
            _rebuild_server_error,
            (type(self), self.message, self.status, self.code, self.field, self.retry_after),
        )


class NoStablePose(ServerError):
    """A 410 ``no_stable_pose`` answer to a robot waiting for the choice: the proposal is
    done and none of its candidates was stable, so no pose will come. ``ends`` counts the
    tested candidates by how their rollouts ended (``{"fell": 12, "still_moving": 3}``)."""

    ends: dict[str, int]

    def __init__(
        self,
        message: str,
        *,
        status: int = 410,
        code: str = "no_stable_pose",
        field: str | None = None,
        retry_after: float | None = None,
        ends: dict[str, int] | None = None,
    ):
        self.ends = dict(ends or {})
        super().__init__(message, status=status, code=code, field=field, retry_after=retry_after)

    def __reduce__(self) -> tuple[object, ...]:
        return (_rebuild_no_pose, (self.message, self.ends))


def _rebuild_no_pose(message: str, ends: dict[str, int]) -> NoStablePose:
    return NoStablePose(message, ends=ends)


class ServerSceneError(ServerError, SceneError):
    """A 400 ``bad_input`` answer: a bad scene or option, refused by the server (``field``
    is its JSON path, ``scene.objects[2].geometry.size``). ``except spots.SceneError``
    catches it as it catches the same error found locally."""

    def __init__(
        self,
        message: str,
        *,
        status: int = 400,
        code: str = "bad_input",
        field: str | None = None,
        retry_after: float | None = None,
    ):
        self.file = None
        self.argument = None
        super().__init__(message, status=status, code=code, field=field, retry_after=retry_after)


def _rebuild_server_error(
    cls: type[ServerError],
    message: str,
    status: int,
    code: str,
    field: str | None,
    retry_after: float | None,
) -> ServerError:
    return cls(message, status=status, code=code, field=field, retry_after=retry_after)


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
