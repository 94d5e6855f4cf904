"""bb-usd: text to structured, editable OpenUSD buildings.

Importing this package registers the bb-usd USD schema plugin, before any stage or schema
registry is touched: registering later fails silently (unknown types, no fallbacks).
"""

from bb_usd.usd.schemas import register_schemas

register_schemas()

__version__ = "0.1.0"
