"""bb-usd: text to structured, editable OpenUSD buildings.

Importing this package registers the bb-usd USD schema plugin, before any stage or schema
registry is touched: registering later fails silently (unknown types, no fallbacks).

The Python API (`bb_usd.generate`, `edit`, `undo`, `rebuild`, `validate`, `export`,
`generate_city`, ...) lives in `bb_usd.api` and is loaded on first use, so `import bb_usd` stays
as light as the plugin.
"""

from importlib import import_module

from bb_usd.usd.schemas import register_schemas

register_schemas()

__version__ = "0.1.0"


def __getattr__(name: str):
    api = import_module("bb_usd.api")  # not `from bb_usd import api`: that asks this hook again
    if name in api.__all__:
        return getattr(api, name)
    raise AttributeError(f"module 'bb_usd' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *import_module("bb_usd.api").__all__])
