"""Helpers shared by the planner tests (tests/ is on pytest's pythonpath)."""

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from bb_usd.layout import Box, Generator, RuleLayout
from bb_usd.rules import build_rule_layout

from conftest import SMALL_HOUSE

# A local server needs no proxy in between, and no LLM settings may leak in from the environment.
LOCAL_ONLY_UNSET = (
    "http_proxy",
    "HTTP_PROXY",
    "https_proxy",
    "HTTPS_PROXY",
    "all_proxy",
    "ALL_PROXY",
    "BB_LLM_BASE_URL",
    "BB_LLM_MODEL",
    "BB_LLM_API_KEY",
    "BB_LLM_TIMEOUT_S",
)


def small_house() -> RuleLayout:
    data = json.loads(SMALL_HOUSE.read_text())
    return build_rule_layout(
        [Box(**b) for b in data["boxes"]], prompt=data["prompt"], seed=data["seed"], generator=Generator(source="user")
    )


def unset_llm_environment(monkeypatch) -> None:
    for name in LOCAL_ONLY_UNSET:
        monkeypatch.delenv(name, raising=False)


# --- A fake OpenAI-compatible server, for the failure paths ------------------------------------


def chat(content: str):
    return 200, {
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}]
    }


class FakeServer:
    """Answers every POST with `reply(request)`, a (status, JSON body) pair, and records requests."""

    def __init__(self):
        self.requests: list[dict] = []
        self.reply = lambda request: chat("{}")
        self.release = threading.Event()  # ends a deliberately slow reply at teardown
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self):
                body = self.rfile.read(int(self.headers["Content-Length"]))
                request = {"path": self.path, "headers": dict(self.headers), "body": json.loads(body)}
                fake.requests.append(request)
                status, reply = fake.reply(request)
                data = json.dumps(reply).encode()
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except OSError:  # the client gave up on a slow reply
                    pass

            def log_message(self, *args):
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.base_url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        # A short poll interval: shutdown() waits up to one interval.
        self.thread = threading.Thread(target=self.httpd.serve_forever, args=(0.01,), daemon=True)
        self.thread.start()

    def close(self):
        self.release.set()
        self.httpd.shutdown()
        self.httpd.server_close()


def accessorised_layout() -> RuleLayout:
    """A wall and a roof, each with an accessory of the same box (so size cannot choose)."""
    parts = [
        {"id": "Wall_0000", "category": "wall", "center_m": (0, 0, 1.5), "size_m": (8, 0.3, 3)},
        {"id": "Roof_0001", "category": "roof", "center_m": (0, 2, 4), "size_m": (8, 4.3, 2)},
    ]
    for i, host, face in ((2, "Wall_0000", "+y"), (3, "Roof_0001", "top")):
        parts.append(
            {
                "id": f"Accessory_000{i}",
                "category": "accessory",
                "center_m": (0, 0.5, 2),
                "size_m": (1.5, 1.5, 1.5),
                "parent": host,
                "attachment": {"target": host, "face": face, "uv": (0.5, 0.5)},
            }
        )
    return RuleLayout(scale_m=8, generator=Generator(source="user"), components=parts)
