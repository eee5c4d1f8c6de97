"""The landing assist in the console: :class:`~backend.assist.service.LandingService` runs
:class:`lru_core.assist.LandingAssist` on every output of the session (in this process, never
on the real-time path) and feeds the REST route, the ``landing`` stream channel and the 3-D
view. Routes: :mod:`backend.api.routes.landing`."""

from .service import LandingService

__all__ = ["LandingService"]
