"""Installed as bb_usd.schemas_usd."""
