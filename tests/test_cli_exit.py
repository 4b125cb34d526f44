"""The console entry point ends the process itself (``cli_common.exit_now``): exit codes,
flushed output and atexit handlers are those of a normal exit."""

from __future__ import annotations

import subprocess
import sys

from marine_ftc.config import builtin_scenario, to_toml


def _run(*args, prefix=""):
    code = f"{prefix}from marine_ftc.cli import main; main()"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)


def test_success_prints_everything_and_exits_0():
    proc = _run("scenario", "export", "paper")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == to_toml(builtin_scenario("paper"))  # the whole (buffered) output arrives


def test_invalid_input_exits_2_with_its_message():
    proc = _run("check", "no-such-scenario")
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and "Traceback" not in proc.stderr


def test_usage_error_exits_2_and_no_arguments_shows_help():
    assert _run("no-such-command").returncode == 2
    assert "Usage" in _run().stdout + _run().stderr


def test_atexit_handlers_still_run():
    proc = _run("controllers", prefix="import atexit; atexit.register(print, 'bye'); ")
    assert proc.returncode == 0 and proc.stdout.rstrip().endswith("bye")


def test_exit_now_waits_for_a_live_non_daemon_thread():
    code = ("import threading, time; from marine_ftc.cli_common import exit_now; "
            "threading.Thread(target=lambda: (time.sleep(0.3), print('thread done'))).start(); exit_now(4)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 4 and proc.stdout.strip() == "thread done"
