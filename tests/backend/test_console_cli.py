"""``lru console`` on the command line: registered through the lru.commands entry point,
token add/list/revoke (printed once, only a hash stored), argument errors."""

from __future__ import annotations

import subprocess

from tests.helpers.console import LRU, write_config

from backend.core.auth import verify_token
from backend.core.state_store import StateStore
from lru_core.cli import build_parser
from lru_core.config import config_from_toml, load_config


def _lru(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([LRU, *args], capture_output=True, text=True, timeout=timeout)


def test_console_is_an_lru_subcommand():
    parser = build_parser()
    args = parser.parse_args(["console", "--simulate", "default", "--port", "0"])
    assert args.command == "console" and args.simulate == "default" and args.port == 0
    args = parser.parse_args(["console", "token", "add", "x", "--role", "control"])
    assert (args.console_command, args.token_command, args.role) == ("token", "add", "control")


def test_token_add_list_revoke(tmp_path):
    config_path = write_config(tmp_path)
    added = _lru("console", "token", "add", "gangway", "--role", "control",
                 "--config", str(config_path))
    assert added.returncode == 0, added.stderr
    token = added.stdout.strip()
    assert token.startswith("lru_") and "shown only this once" in added.stderr
    store = StateStore(load_config(config_path).console.state_dir)
    assert verify_token(store, token).actor == "gangway"
    store.close()
    listed = _lru("console", "--config", str(config_path), "token", "list")
    assert "gangway" in listed.stdout and "control" in listed.stdout
    secret = token.removeprefix("lru_")  # url-safe base64: it may hold "_" itself
    assert secret not in listed.stdout
    again = _lru("console", "token", "add", "gangway", "--role", "viewer",
                 "--config", str(config_path))
    assert again.returncode == 2 and "exists already" in again.stderr
    assert _lru("console", "token", "revoke", "gangway", "--config",
                str(config_path)).returncode == 0
    store = StateStore(load_config(config_path).console.state_dir)
    assert verify_token(store, token) is None
    store.close()
    gone = _lru("console", "token", "revoke", "gangway", "--config", str(config_path))
    assert gone.returncode == 2 and "no token named" in gone.stderr


def test_bad_arguments_are_refused_with_a_message(tmp_path):
    r = _lru("console", "--replay", str(tmp_path / "missing.sqlite"))
    assert r.returncode == 2 and "does not exist" in r.stderr
    r = _lru("console", "token", "add", "x", "--role", "admin")
    assert r.returncode == 2 and "invalid choice" in r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[console]\nport = 99999\n")
    r = _lru("console", "--config", str(bad), "--simulate", "default")
    assert r.returncode == 2 and "console.port" in r.stderr


def test_stream_compression_is_off_unless_the_config_asks():
    from backend.cli import uvicorn_config

    assert uvicorn_config(object(), load_config(None)).ws_per_message_deflate is False
    asked = config_from_toml("[console.stream]\nper_message_deflate = true\n")
    assert uvicorn_config(object(), asked).ws_per_message_deflate is True
