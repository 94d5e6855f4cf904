"""bb_usd.dataset."""
