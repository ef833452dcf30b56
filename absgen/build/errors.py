"""The one error a build raises: what failed, and what to try next."""


class BuildError(RuntimeError):
    """A build failed; the message says why and what to try next."""
