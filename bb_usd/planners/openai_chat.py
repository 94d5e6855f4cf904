"""The `openai` planner: one OpenAI-compatible chat client (OpenAI, Ollama, vLLM, llama.cpp
server, LM Studio all speak `POST {base_url}/chat/completions`).

The model picks one style family and material per category present in the layout (one palette
per building; a category whose styles differ by what they stand on, the accessories, gets one
key per host, "accessory on wall" and "accessory on roof"), constrained by a JSON Schema built
from the asset library's category templates (`chat_schema.py`), so a new asset style extends
the schema with no code change. The answer is validated again here (servers differ in how
strictly they enforce a schema). Bad answers and
transient HTTP failures are retried within a bounded number of attempts and one total time
budget; when they run out, the offline `embedding` planner styles the layout instead, after one
warning line.

The API key only ever goes into the Authorization header. Every text that comes back from the
server (error bodies, answers, rationales) passes through `_redact`, so a server that echoes the
key cannot leak it into a warning, an exception or a layer.
"""

from __future__ import annotations

import http.client
import itertools
import json
import logging
import os
import time
import urllib.error
import urllib.request
from collections import Counter

from pydantic import ValidationError

from bb_usd.assets.templates import templates
from bb_usd.edit_ops import REGENERABLE, SetVariant
from bb_usd.errors import InputError
from bb_usd.layout import RuleLayout, Style
from bb_usd.planners import get_planner
from bb_usd.planners.chat_schema import (
    ANSWER,
    EDIT_ANSWER,
    EDIT_SYSTEM_PROMPT,
    OP_TOKENS,
    SYSTEM_PROMPT,
    CategoryChoice,
    Palette,
    component_key,
    describe_options,
    max_ops,
    ops_schema,
    palette_keys,
    style_schema,
    whole_categories,
)
from bb_usd.planners.instructions import Instruction
from bb_usd.planners.phrases import component_side, footprint_centre, storey_height, storey_zone

log = logging.getLogger(__name__)

SCHEMA_NAME = "bb_usd_styles"
# Transient server states worth another try; any other 4xx (bad key, unknown model, a schema the
# server rejects) fails the same way every time, so it goes straight to the fallback.
RETRYABLE_HTTP = frozenset({408, 409, 429, 500, 502, 503, 504})
DEFAULT_TIMEOUT_S = 120.0  # for all attempts together; BB_LLM_TIMEOUT_S overrides it
RETRY_PAUSE_S = 0.5  # after a transport failure only: a bad answer is retried at once
RATIONALE_CHARS = 240  # a rationale lands in a USD attribute; a rambling model is clipped
REASON_CHARS = 200
TOKENS_PER_CATEGORY = 96  # bounds the answer, so a model that rambles in a rationale stops


class AttemptFailed(Exception):
    """One attempt's failure and whether another try may help. Its reason may hold server text:
    `_ask` redacts it before it goes anywhere."""

    def __init__(self, reason: str, retryable: bool = True):
        super().__init__(reason)
        self.retryable = retryable


class OpenAIPlanner:
    name = "openai"

    def __init__(
        self,
        base_url: str | None = None,
        model: str | None = None,
        api_key: str | None = None,
        timeout_s: float | None = None,
        retries: int = 2,
    ):
        base_url = base_url or os.environ.get("BB_LLM_BASE_URL", "")
        model = model or os.environ.get("BB_LLM_MODEL", "")
        if timeout_s is None:  # a slow local model may need more than the default
            text = os.environ.get("BB_LLM_TIMEOUT_S", "") or str(DEFAULT_TIMEOUT_S)
            try:
                timeout_s = float(text)
            except ValueError:
                raise InputError(f"BB_LLM_TIMEOUT_S: expected seconds, got {text!r}") from None
        if not base_url:
            raise InputError(
                "BB_LLM_BASE_URL: not set; the openai planner needs the server's base URL "
                "(e.g. http://127.0.0.1:8080/v1)"
            )
        if not base_url.startswith(("http://", "https://")):
            raise InputError(f"BB_LLM_BASE_URL: expected an http:// or https:// URL, got {base_url!r}")
        if not model:
            raise InputError("BB_LLM_MODEL: not set; the openai planner needs a model name")
        if not 0 < timeout_s < float("inf"):
            raise InputError(f"timeout_s: must be a positive number of seconds, got {timeout_s!r}")
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
            raise InputError(f"retries: must be a whole number >= 0, got {retries!r}")
        self.url = base_url.rstrip("/") + "/chat/completions"
        self.model = model
        key = api_key or os.environ.get("BB_LLM_API_KEY", "")
        # http.client would quote a bad header value, the key, in its exception: refuse it first.
        if not (key.isascii() and key.isprintable()) or " " in key:
            raise InputError("BB_LLM_API_KEY: must be printable ASCII without spaces")
        self._api_key = key
        self.timeout_s = float(timeout_s)
        self.retries = retries
        self.templates = templates()

    def __repr__(self) -> str:  # never the key
        return f"OpenAIPlanner(url={self.url!r}, model={self.model!r})"

    def plan(self, prompt: str, layout: RuleLayout) -> RuleLayout:
        keys = palette_keys(layout, self.templates)
        try:
            answer = self._ask(
                *self._style_request(prompt, layout, keys), check=lambda content: self._check(content, keys, layout)
            )
        except AttemptFailed as exc:
            fallback = get_planner()  # the offline default, `embedding`
            log.warning("bb-usd: warning: LLM planner failed (%s); falling back to the %s planner", exc, fallback.name)
            return fallback.plan(prompt, layout)
        palette = {
            key: Style(
                family=choice.family,
                material=choice.material,
                source=self.name,
                rationale=self._redact(choice.rationale, RATIONALE_CHARS) or "no reason given",
            )
            for key, choice in answer.items()
        }
        components = []
        for c in layout.components:
            style = palette[component_key(layout, c, self.templates)]
            components.append(
                c.model_copy(
                    update={
                        "style": style,
                        "subcomponents": list(self.templates[c.category].subcomponents[style.family]),
                    }
                )
            )
        return layout.model_copy(update={"components": components})

    def instruct(self, instruction: str, layout: RuleLayout) -> Instruction:
        """An edit instruction as operations, chosen by the model under a JSON Schema whose enums
        are this building's component ids and its templates' values; on failure, the embedding
        planner's reading of it, after one warning line."""
        try:
            return self._ask(
                *self._instruction_request(instruction, layout), check=lambda content: self._check_ops(content, layout)
            )
        except AttemptFailed as exc:
            fallback = get_planner()
            log.warning("bb-usd: warning: LLM planner failed (%s); falling back to the %s planner", exc, fallback.name)
            return fallback.instruct(instruction, layout)

    def _instruction_request(self, instruction: str, layout: RuleLayout) -> tuple[list[dict], dict, int]:
        storey_m, centre = storey_height(layout), footprint_centre(layout)
        lines = [
            f"- {c.id}: {c.category}, storey {storey_zone(c, storey_m) or 'all'}, side "
            f"{component_side(c, centre) or '-'}, style {c.style.family if c.style else '-'}, "
            f"material {c.style.material if c.style else '-'}"
            for c in layout.components
        ]
        categories = list(dict.fromkeys(c.category for c in layout.components))
        user = "\n".join(
            [
                f"Instruction: {instruction}",
                "Components:",
                *lines,
                "Allowed choices:\n" + describe_options(whole_categories(categories, self.templates), self.templates),
            ]
        )
        messages = [{"role": "system", "content": EDIT_SYSTEM_PROMPT}, {"role": "user", "content": user}]
        return messages, ops_schema(layout, self.templates), OP_TOKENS * max_ops(layout) + 64

    def _check_ops(self, content: str, layout: RuleLayout) -> Instruction:
        try:
            answered = EDIT_ANSWER.validate_json(content).ops
        except ValidationError as exc:
            error = exc.errors()[0]
            raise AttemptFailed(f"answer: {'.'.join(str(p) for p in error['loc'])}: {error['msg']}") from None
        if not answered:
            raise AttemptFailed("answer: no operations")
        reading = Instruction()
        ids = {c.id: c for c in layout.components}
        for number, answer in enumerate(dict.fromkeys(answered)):  # the same operation twice means it once
            if answer.op == "regenerate":
                if answer.value not in REGENERABLE:
                    raise AttemptFailed(
                        f"answer: ops.{number}: only {', '.join(REGENERABLE)} can be regenerated, not {answer.value!r}"
                    )
                if answer.value not in reading.regenerate:
                    reading.regenerate.append(answer.value)
                continue
            if answer.target not in ids:
                raise AttemptFailed(f"answer: ops.{number}: {answer.target!r} is not a component of this building")
            try:
                op = answer.edit_op()
            except ValueError as exc:
                reason = exc.errors()[0]["msg"] if isinstance(exc, ValidationError) else str(exc)
                raise AttemptFailed(f"answer: ops.{number}: {reason}") from None
            category = ids[answer.target].category
            if isinstance(op, SetVariant) and op.value not in self.templates[category].allowed(op.key):
                raise AttemptFailed(f"answer: ops.{number}: {op.value!r} is not a {category} {op.key}")
            reading.ops.append(op)
        return reading

    def _style_request(self, prompt: str, layout: RuleLayout, keys: Palette) -> tuple[list[dict], dict, int]:
        counts = Counter(component_key(layout, c, self.templates) for c in layout.components)
        building = "\n".join(
            filter(
                None,
                [
                    f"Building description: {prompt or '(none)'}",
                    f"Storeys: {layout.storeys}" if layout.storeys else "",
                    "Components: " + ", ".join(f"{counts[key]} {key}" for key in keys),
                    "Allowed choices:\n" + describe_options(keys, self.templates),
                ],
            )
        )
        messages = [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": building}]
        return messages, style_schema(keys, self.templates), TOKENS_PER_CATEGORY * len(keys) + 64

    def _ask(self, messages: list[dict], schema: dict, max_tokens: int, check):
        """Up to 1 + retries attempts within timeout_s in all; `check(content)` turns a reply into
        the answer or raises AttemptFailed. Raises the last failure, redacted."""
        # Every listed server takes max_tokens and temperature; 0 makes a re-plan repeatable.
        request = {
            "model": self.model,
            "messages": messages,
            "temperature": 0,
            "max_tokens": max_tokens,
            "response_format": {
                "type": "json_schema",
                "json_schema": {"name": SCHEMA_NAME, "strict": True, "schema": schema},
            },
        }
        deadline = time.monotonic() + self.timeout_s
        attempts = 1 + self.retries
        for attempt in itertools.count(1):
            content = None
            try:
                content = self._post(request, deadline - time.monotonic())
                return check(content)
            except AttemptFailed as exc:
                reason = self._redact(str(exc), REASON_CHARS)
                # A transport failure waits a little before the next try; a bad answer need not.
                pause = RETRY_PAUSE_S if content is None else 0.0
                if not exc.retryable:
                    raise AttemptFailed(f"{reason}; not retried") from None
                if attempt == attempts:
                    raise AttemptFailed(f"{reason}; gave up at attempt {attempt} of {attempts}") from None
                if time.monotonic() + pause >= deadline:
                    raise AttemptFailed(f"{reason}; timeout_s={self.timeout_s:g} used up") from None
                if content is None:
                    time.sleep(pause)
                else:  # show the model its mistake: at temperature 0 a bare retry repeats it
                    messages.extend(
                        [
                            {"role": "assistant", "content": content},
                            {
                                "role": "user",
                                "content": f"That answer was invalid ({reason}). "
                                "Answer again with JSON matching the schema.",
                            },
                        ]
                    )

    def _post(self, body: dict, timeout_s: float) -> str:
        """One chat-completion request; the answer's message content.

        The stdlib client, because httpx is not among the dependencies and one JSON POST with a
        timeout needs nothing more (the openai SDK is deliberately not used). Its timeout bounds
        each socket wait, not the whole transfer, which is precise enough for a total budget.
        """
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if self._api_key:
            headers["Authorization"] = f"Bearer {self._api_key}"
        request = urllib.request.Request(self.url, data=json.dumps(body).encode(), headers=headers, method="POST")
        try:
            with urllib.request.urlopen(request, timeout=timeout_s) as response:
                raw = response.read()
        except urllib.error.HTTPError as exc:
            detail = _error_message(exc.read())
            raise AttemptFailed(
                f"HTTP {exc.code} from {self.url}" + (f": {detail}" if detail else ""),
                retryable=exc.code in RETRYABLE_HTTP,
            ) from None
        except urllib.error.URLError as exc:  # connecting failed, timeouts while connecting included
            if isinstance(exc.reason, TimeoutError):
                raise AttemptFailed(f"no answer from {self.url} within {timeout_s:.1f} s") from None
            raise AttemptFailed(f"cannot reach {self.url}: {exc.reason}") from None
        except TimeoutError:
            raise AttemptFailed(f"no answer from {self.url} within {timeout_s:.1f} s") from None
        except (OSError, http.client.HTTPException) as exc:  # e.g. a reset or a cut-off answer
            raise AttemptFailed(f"connection to {self.url} failed: {type(exc).__name__} {exc}") from None
        try:
            content = json.loads(raw)["choices"][0]["message"]["content"]
        except (ValueError, KeyError, IndexError, TypeError, RecursionError):
            raise AttemptFailed("the server's reply is not a chat completion") from None
        if not isinstance(content, str):
            raise AttemptFailed("the server's reply has no text content") from None
        return content

    def _check(self, content: str, keys: Palette, layout: RuleLayout) -> dict[str, CategoryChoice]:
        """The answer, valid against the library and with every style standing on its host's
        chosen style, or AttemptFailed naming the first fault."""
        try:
            answer = ANSWER.validate_json(content)
        except ValidationError as exc:
            error = exc.errors()[0]
            where = ".".join(str(p) for p in error["loc"])
            raise AttemptFailed(f"answer: {where + ': ' if where else ''}{error['msg']}") from None
        for key in keys:
            if key not in answer:
                raise AttemptFailed(f"answer: {key}: missing")
        for key, choice in answer.items():
            if key not in keys:
                raise AttemptFailed(f"answer: {key!r}: not a category of this layout")
            category, styles = keys[key]
            template = self.templates[category]
            if choice.family not in [v.name for v in styles]:
                raise AttemptFailed(
                    f"answer: {key}.family: {choice.family!r} is not one of its styles "
                    f"({', '.join(v.name for v in styles)})"
                )
            if choice.material not in template.style_materials[choice.family]:
                raise AttemptFailed(
                    f"answer: {key}.material: {choice.material!r} is not a material of {category} style {choice.family}"
                )
        for comp in layout.components:
            if comp.attachment is None:
                continue
            key, host = component_key(layout, comp, self.templates), layout.component(comp.attachment.target)
            family, host_family = answer[key].family, answer[component_key(layout, host, self.templates)].family
            fitting = [v.name for v in self.templates[comp.category].styles_on(host.category, host_family)]
            if family not in fitting:
                raise AttemptFailed(
                    f"answer: {key}.family: {family!r} does not stand on a {host_family} "
                    f"{host.category} (styles that do: {', '.join(fitting)})"
                )
        return answer

    def _redact(self, text: str, limit: int) -> str:
        """Server text made safe to show: the key removed, one line, at most `limit` characters."""
        if self._api_key:
            text = text.replace(self._api_key, "[redacted]")
        text = " ".join(text.split())
        return text if len(text) <= limit else text[: limit - 1] + "…"


def _error_message(body: bytes) -> str:
    """The `error.message` of an OpenAI-style error body, else its first line of text."""
    text = body.decode("utf-8", "replace")
    try:
        error = json.loads(text)["error"]
        return str(error["message"] if isinstance(error, dict) else error)
    except (ValueError, KeyError, TypeError, RecursionError):
        return text.strip().splitlines()[0] if text.strip() else ""
