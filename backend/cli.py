"""``lru console``: serve the operator console; ``lru console token add|list|revoke``.

Registered as an ``lru`` subcommand through the ``lru.commands`` entry point (pyproject), so
that lru_core's command line does not import web code. Heavy imports stay inside ``run``.
"""

from __future__ import annotations

import argparse
import sys

NAME = "console"
HELP = (
    "Serve the operator console (REST and WebSocket API v1, browser panel) with the live "
    "path in its own real-time process; 'lru console token ...' manages API tokens."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", help="TOML overriding the built-in defaults")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--simulate", metavar="SCENARIO",
                        help="emulate the scenario's sensors on 127.0.0.1")
    source.add_argument("--replay", metavar="REC.sqlite", help="replay a recording")
    parser.add_argument("--speed", type=float, default=1.0, metavar="X",
                        help="replay speed factor (with --replay; default 1)")
    parser.add_argument("--loop", action="store_true", help="replay in a loop (with --replay)")
    parser.add_argument("--host", help="bind address (default console.host, 127.0.0.1)")
    parser.add_argument("--port", type=int, help="port (default console.port, 8000; 0 = any)")
    parser.add_argument(
        "--keep-realtime", action="store_true",
        help="leave the real-time process running when the console stops (a new console "
        "attaches to it)")
    sub = parser.add_subparsers(dest="console_command", metavar="token")
    token = sub.add_parser("token", help="manage API tokens (stored as salted hashes)")
    actions = token.add_subparsers(dest="token_command", required=True, metavar="ACTION")
    add = actions.add_parser("add", help="create a token; it is printed once")
    add.add_argument("name", help="who or what uses it, e.g. gangway-control")
    add.add_argument("--role", required=True, choices=("viewer", "operator", "control"))
    lst = actions.add_parser("list", help="list the tokens (names and roles, never secrets)")
    rev = actions.add_parser("revoke", help="delete a token and end its browser logins")
    rev.add_argument("name")
    for p in (add, lst, rev):
        p.add_argument("--config", default=argparse.SUPPRESS,
                       help="TOML whose console.state_dir holds the tokens")


def _token_command(args: argparse.Namespace, config) -> int:
    from .core.auth import create_token
    from .core.state_store import StateStore

    store = StateStore(config.console.state_dir)
    try:
        if args.token_command == "add":
            try:
                token = create_token(store, args.name, args.role)
            except ValueError as err:
                print(f"lru console token add: {err}", file=sys.stderr)
                return 2
            print(token)
            print(f"token {args.name!r} ({args.role}) added to {store.path}. It is shown only "
                  "this once: keep it now. Use it as 'Authorization: Bearer <token>' or log in "
                  "with it in the browser.", file=sys.stderr)
        elif args.token_command == "list":
            tokens = store.tokens()
            if not tokens:
                print(f"no tokens in {store.path}")
            for t in tokens:
                print(f"{t.name:24s} {t.role:9s} created {t.created_utc[:19]}Z  id {t.id}")
        else:
            if not store.revoke_token(args.name):
                print(f"lru console token revoke: no token named {args.name!r}",
                      file=sys.stderr)
                return 2
            print(f"token {args.name!r} revoked")
        return 0
    finally:
        store.close()


def _bind(host: str, port: int, *, send_buffer_bytes: int):
    import socket

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    # Accepted connections inherit it. Left to autotuning, the kernel would queue up to 4 MB
    # for a stalled stream client (tens of seconds of stale frames) before its slot drops.
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, send_buffer_bytes)
    sock.bind((host.strip("[]"), port))
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def uvicorn_config(app, config):
    """The web server's settings; the stream's WebSocket options come from
    ``[console.stream]`` and ``[console]``
    (:class:`lru_core.config.console.ConsoleStreamConfig`)."""
    import uvicorn

    # uvloop and httptools (uvicorn's own fast paths): with them the stream's p99 at 50
    # clients fell from ~55 to ~15 ms (scripts/bench_console.py, README). A stream client
    # sends nothing we need: its messages are bounded like request bodies.
    return uvicorn.Config(app, log_level="warning", access_log=False, lifespan="on",
                          loop="uvloop", http="httptools", ws="websockets-sansio",
                          ws_per_message_deflate=config.console.stream.per_message_deflate,
                          ws_max_size=config.console.max_body_bytes)


def run(args: argparse.Namespace) -> int:
    import logging
    from pathlib import Path

    from lru_core.config import ConfigError, load_config

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        config = load_config(args.config)
    except ConfigError as err:
        print(f"lru console: {err}", file=sys.stderr)
        return 2
    if args.console_command == "token":
        return _token_command(args, config)

    import uvicorn

    from .core.session import SourceSpec
    from .core.settings import ConsoleSettings
    from .main import ConsoleStartError, create_app

    if args.replay is not None:
        if not Path(args.replay).is_file():
            print(f"lru console: recording {args.replay} does not exist", file=sys.stderr)
            return 2
        if not args.speed > 0:
            print("lru console: --speed must be > 0", file=sys.stderr)
            return 2
        source = SourceSpec(kind="replay", scenario=None, recording=Path(args.replay),
                            speed=args.speed, loop=args.loop)
    elif args.simulate is not None:
        source = SourceSpec(kind="simulate", scenario=args.simulate, recording=None)
    else:
        source = SourceSpec(kind="live", scenario=None, recording=None)
    host = args.host or config.console.host
    port = config.console.port if args.port is None else args.port
    try:
        sock = _bind(host, port,
                     send_buffer_bytes=config.console.stream.send_buffer_kib * 1024)
    except OSError as err:
        print(f"lru console: cannot bind {host}:{port}: {err.strerror}", file=sys.stderr)
        return 2
    port = sock.getsockname()[1]
    settings = ConsoleSettings(config=config, source=source, config_path=args.config,
                               host=host, port=port,
                               stop_realtime_on_exit=not args.keep_realtime)
    try:
        app = create_app(settings)
    except ConsoleStartError as err:
        sock.close()
        print(f"lru console: {err}", file=sys.stderr)
        return 2
    shown = f"[{host}]" if ":" in host else host
    print(f"LRU console: http://{shown}:{port}/  (API v1 at /api/v1, docs at /api/docs; "
          f"source {source.kind}{' ' + str(args.simulate or args.replay or '')})",
          flush=True)
    server = uvicorn.Server(uvicorn_config(app, config))
    server.run(sockets=[sock])
    return 0 if server.started else 3

