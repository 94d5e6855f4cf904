"""Installed as bb_usd.asset_prims."""
