"""Configuration of the operator console (``lru console``): the web service, its auth, the
output gate, recordings made from the console and the 3-D scene.

The console runs the live path in a separate real-time process; the settings here that the
real-time side needs (the output gate) are read there from the same validated config.
"""

from __future__ import annotations

from pydantic import Field, field_validator

from ._base import StrictModel


class ConsoleAuthConfig(StrictModel):
    """Who may read and write (tokens are managed with ``lru console token``)."""

    anonymous_read: bool = Field(
        False,
        description=(
            "Allow reads without a token on a non-loopback bind. Reads are always anonymous "
            "when the service is bound to loopback."
        ),
    )
    session_ttl_s: float = Field(
        12 * 3600.0, gt=0.0, le=7 * 86_400.0,
        description="Lifetime of a browser login cookie, s.",
    )
    login_attempts_per_minute: int = Field(
        5, ge=1, le=1000, description="Failed logins per client address and minute before 429."
    )
    allowed_origins: tuple[str, ...] = Field(
        (),
        description=(
            "Extra browser origins (scheme://host[:port]) allowed to change state and open "
            "WebSockets, besides the console's own. Requests without an Origin header (the "
            "gangway control, scripts) are not browser requests and are not checked."
        ),
    )

    @field_validator("allowed_origins")
    @classmethod
    def _origins_have_a_scheme(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        for origin in value:
            if not origin.startswith(("http://", "https://")) or origin.endswith("/"):
                raise ValueError(
                    f"{origin!r} is not an origin: write scheme://host[:port], no trailing /"
                )
        return value


class ConsoleOutputConfig(StrictModel):
    """The output gate (SceneScan / DNV practice): telegrams are marked valid only while on."""

    enabled_at_start: bool = Field(
        False, description="Gate state when the real-time process starts (off: DNV practice)."
    )
    drop_after_s: float = Field(
        2.0, ge=0.0, le=60.0,
        description="The gate switches itself off when the status leaves OK for this long, s.",
    )


class ConsoleSceneConfig(StrictModel):
    """The viser 3-D view."""

    rate_hz: float = Field(10.0, gt=0.0, le=25.0, description="Scene update rate, Hz.")
    port: int = Field(
        8081, ge=0, le=65535,
        description="Port viser serves its client on (it moves on if busy; 0 picks any).",
    )


class ConsoleStreamConfig(StrictModel):
    """The WebSocket ``/api/v1/stream``: one latest-only slot per client."""

    max_clients: int = Field(
        64, ge=1, le=1000, description="WebSocket clients at once; more are refused (1013)."
    )
    status_rate_hz: float = Field(
        1.0, gt=0.0, le=10.0, description="Rate of the status channel's frames, Hz."
    )
    send_buffer_kib: int = Field(
        128, ge=16, le=4096,
        description=(
            "Kernel send buffer of each connection, KiB (Linux doubles it). Bounds how far a "
            "stalled stream client falls behind before its slot starts dropping frames: "
            "the default, 256 KiB in effect, is under a second of poses and scans."
        ),
    )
    per_message_deflate: bool = Field(
        False,
        description=(
            "Accept the permessage-deflate extension that browsers and websockets clients "
            "offer. Off: compressing each frame per client was most of the web process's "
            "event-loop time at 5 clients x 100 Hz and a third of the stream's latency; a "
            "pose frame is ~1 KB, a scene frame tens of KB at the scene rate, small for a "
            "vessel LAN. Turn on for a slow link."
        ),
    )


class ConsoleConfig(StrictModel):
    """Settings of ``lru console``."""

    host: str = Field("127.0.0.1", min_length=1, description="Address the web service binds.")
    port: int = Field(8000, ge=0, le=65535, description="Port of the web service (0 = any).")
    state_dir: str = Field(
        "console-data",
        description=(
            "Folder of the console's own state (console.sqlite: boxes, tokens, audit log, "
            "settings) and the real-time process's channel socket."
        ),
    )
    recordings_dir: str = Field(
        "console-data/recordings", description="Folder recordings made from the console go to."
    )
    min_free_gb: float = Field(
        1.0, ge=0.0, description="A recording does not start, and stops, below this free space."
    )
    max_body_bytes: int = Field(
        65_536, ge=1024, description="Requests with a larger body are refused with 413."
    )
    realtime_nice: int | None = Field(
        -10, ge=-20, le=19,
        description=(
            "Niceness the real-time process asks for, for all its threads (Linux; negative "
            "needs root or CAP_SYS_NICE). Refused, it says so in /status `priority` and the "
            "web process lowers itself to web_nice_fallback instead. Null: leave both as is."
        ),
    )
    realtime_fifo_priority: int | None = Field(
        None, ge=1, le=99,
        description=(
            "SCHED_FIFO priority the real-time process's threads ask for with a live or "
            "simulated source (Linux; needs root or CAP_SYS_NICE; refused, niceness alone, "
            "said in /status `priority`), e.g. 10 on the vessel's LRU computer. A woken sensor "
            "or pipeline thread then takes a core at once instead of after a web thread's "
            "slice. Off by default: a real-time thread preempts everything else on the "
            "machine (other consoles, tests, a desktop); set it where the console is the "
            "machine's real-time service. Never for a replay, which runs as fast as it may. "
            "Null: niceness only."
        ),
    )
    web_nice_fallback: int | None = Field(
        5, ge=0, le=19,
        description=(
            "Niceness the web process takes when the real-time process could not raise its "
            "own priority (raising niceness is always allowed). Null: never."
        ),
    )
    gil_switch_interval_s: float = Field(
        0.0005, gt=0.0, le=0.1,
        description=(
            "The web process's Python thread switch interval (sys.setswitchinterval), s. "
            "Below the 5 ms default so that the event loop, woken by an output from the "
            "real-time process, gets the interpreter within a fraction of a millisecond "
            "while the scene or landing-assist thread computes (as live.gil_switch_interval_s "
            "does for the real-time process)."
        ),
    )
    auth: ConsoleAuthConfig = ConsoleAuthConfig()
    output: ConsoleOutputConfig = ConsoleOutputConfig()
    scene: ConsoleSceneConfig = ConsoleSceneConfig()
    stream: ConsoleStreamConfig = ConsoleStreamConfig()
