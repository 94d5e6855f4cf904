"""bb_usd.pcg."""
