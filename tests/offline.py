"""Running the CLI with the network blocked, and every attempt to reach it recorded.

Two layers, so the check can fail and cannot be fooled: `unshare -rn` puts the process in a
network namespace of its own with no interface but a down loopback (any connect fails, in Python
or in C), and a `sys.addaudithook` in a sitecustomize records each Python-level attempt
(`socket.connect` to an address, `socket.getaddrinfo`) to a log, so a library that catches the
failure and carries on (a model hub falling back to its cache, say) is still seen.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

HOOK = """
import sys

def _record(event, args):
    # getaddrinfo's arguments are (host, port, ...); connect's (socket, address), an address
    # being a tuple for the internet families and a path for unix sockets (not the network).
    if event == "socket.getaddrinfo" or (event == "socket.connect" and isinstance(args[1], tuple)):
        seen = args if event == "socket.getaddrinfo" else args[1]
        with open({log!r}, "a", encoding="utf-8") as log:
            log.write(f"{{event}} {{seen!r}}\\n")

sys.addaudithook(_record)
"""
# Variables that would configure a network peer or paper over one: not inherited.
STRIPPED = (
    "BB_LLM_BASE_URL",
    "BB_LLM_MODEL",
    "BB_LLM_API_KEY",
    "HF_HUB_OFFLINE",
    "TRANSFORMERS_OFFLINE",
    "HTTP_PROXY",
    "HTTPS_PROXY",
    "http_proxy",
    "https_proxy",
)


def run_offline(argv: list[str], workdir: Path) -> tuple[subprocess.CompletedProcess, list[str]]:
    """Run `argv` with no network; returns the result and the network attempts it made."""
    unshare = shutil.which("unshare")
    assert unshare, "the no-network tests need util-linux's unshare"
    hook_dir = workdir / "offline-hook"
    hook_dir.mkdir(parents=True, exist_ok=True)
    log = hook_dir / "attempts.log"
    log.unlink(missing_ok=True)
    (hook_dir / "sitecustomize.py").write_text(HOOK.format(log=str(log)), encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if k not in STRIPPED}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(hook_dir), env.get("PYTHONPATH")]))
    result = subprocess.run([unshare, "-rn", *map(str, argv)], capture_output=True, text=True, cwd=workdir, env=env)
    attempts = log.read_text(encoding="utf-8").splitlines() if log.is_file() else []
    return result, attempts
