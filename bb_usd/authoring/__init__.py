"""The asset authoring tool: writes the component asset library into asset_prims/
(`python -m bb_usd.authoring`). It builds each asset's geometry with PCG's own tile and stretch
code, so it sits above `bb_usd.pcg`; nothing in the pipeline imports it.
"""
