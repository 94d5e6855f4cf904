"""Installed as bb_usd.model."""
