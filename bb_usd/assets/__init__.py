"""The component asset library as PCG and the planners read it: the library reader
(`library.py`), the per-category templates built from it (`templates.py`) and the stretch and
tile specs that asset files declare (`specs.py`).

The rule that keeps the arrow one way: this package imports nothing from `bb_usd.pcg`; PCG
imports it. The tool that writes the library lives above PCG, in `bb_usd.authoring`.
"""
