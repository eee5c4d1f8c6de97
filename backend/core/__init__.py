"""The console's core below the web layer: the real-time process, its channel, its supervisor
and :class:`~backend.core.session.ConsoleSession`, the one object the FastAPI app talks to.

* :mod:`.realtime` — ``python -m backend.core.realtime``: the live path
  (:class:`~lru_core.live.session.LiveSession`) in its own process, serving the channel;
* :mod:`.channel` — length-prefixed frames on a Unix socket (outputs, status, scene, events,
  commands and their acknowledgements);
* :mod:`.supervisor` — spawns the real-time process in its own session, restarts it with
  back-off, re-attaches to a live one;
* :mod:`.session` — :class:`ConsoleSession`;
* :mod:`.scene_frame` — :class:`SceneFrame`, the scans and detections of one scene update.
"""
