"""Sphinx configuration: Markdown pages (MyST) with MathJax-rendered equations."""

project = "epicycle"
author = "epicycle developers"
extensions = ["myst_parser"]
myst_enable_extensions = ["dollarmath", "amsmath"]
source_suffix = {".md": "markdown"}
master_doc = "index"
exclude_patterns = ["_build", "derived/variants"]  # epicycle document output
html_theme = "alabaster"
suppress_warnings = ["myst.header"]
