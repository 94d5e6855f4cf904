"""`generate` makes no network call unless an LLM endpoint is configured (see tests/offline.py).

The full run with the shipped model is `test_generate_uses_the_shipped_model_and_validates` in
tests/model/test_shipped_model.py, which runs offline; here the harness itself is shown to catch a call.
"""

import sys

from offline import run_offline


def test_the_harness_records_and_blocks_a_network_call(tmp_path):
    probe = (
        "import urllib.request\ntry:\n    urllib.request.urlopen('http://example.com', timeout=5)\n"
        "except OSError as exc:\n    print(type(exc).__name__)\nelse:\n    print('reached')\n"
    )
    result, attempts = run_offline([sys.executable, "-c", probe], tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() != "reached"
    assert any("example.com" in attempt for attempt in attempts), attempts


def test_the_harness_sees_a_connect_by_address(tmp_path):
    probe = "import socket\ns = socket.socket()\nprint(s.connect_ex(('203.0.113.7', 80)))\n"
    result, attempts = run_offline([sys.executable, "-c", probe], tmp_path)
    assert result.stdout.strip() not in ("", "0"), result.stderr  # unreachable: no interface
    assert any("203.0.113.7" in attempt for attempt in attempts), attempts
