"""TOML model configurations: structural options plus SI parameter values.

Format (``configs/lin_parker.toml`` is an example)::

    [model]                 # ModelOptions fields
    planets = 3
    support = "linear"

    [parameters]            # SI values by parameter name (see docs/model/parameters.md)
    m_s = 0.40

    [tables]                # optional runtime tables, by table name (lists of N/m)
    k_sp_table = [...]

Files are parsed with :mod:`tomllib` (no evaluation of their text).  Unknown sections,
keys and parameter names, and non-numeric values, are errors naming the key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import fields
from pathlib import Path

from .planetary import ModelOptions

_OPTION_TYPES = {f.name: f.type for f in fields(ModelOptions)}


class ConfigError(ValueError):
    """A configuration file with a bad key or value; the message names both."""


def options_from_table(table: dict, where: str = "[model]") -> ModelOptions:
    kw = {}
    for k, v in table.items():
        if k not in _OPTION_TYPES:
            import difflib
            close = difflib.get_close_matches(k, list(_OPTION_TYPES), n=1, cutoff=0.6)
            raise ConfigError(f"{where}: unknown key {k!r}"
                              + (f"; did you mean {close[0]!r}?" if close else "")
                              + f" (allowed: {sorted(_OPTION_TYPES)})")
        if k == "faults":   # fault sites (model/features.py FaultSite)
            if not isinstance(v, list) or not all(
                    isinstance(f, list) and len(f) in (2, 3) and isinstance(f[0], str)
                    and isinstance(f[1], int) and not isinstance(f[1], bool)
                    and (len(f) == 2 or isinstance(f[2], str)) for f in v):
                raise ConfigError(f"{where}: faults = {v!r} must be a list of [kind, planet] "
                                  "or [kind, planet, part] (e.g. [\"tooth_crack\", 0, \"sun\"])")
            v = tuple(tuple(f) for f in v)
        kw[k] = v
    try:
        opts = ModelOptions(**kw)
        opts.check()
    except ValueError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    return opts


def load_config(path) -> tuple[ModelOptions, dict, dict]:
    """Read a model configuration: ``(options, values, tables)``."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"config file {str(path)!r} is a folder, not a file")
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a UTF-8 text file (byte {exc.start}); a TOML "
                          "configuration is needed") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    unknown = set(data) - {"model", "parameters", "tables", "meta"}
    if unknown:
        raise ConfigError(f"{path}: unknown section(s) {sorted(unknown)} (allowed: meta, model, "
                          "parameters, tables)")
    for sec in ("model", "parameters", "tables"):
        if sec in data and not isinstance(data[sec], dict):
            raise ConfigError(f"{path}: {sec} = {data[sec]!r} must be a table [{sec}]")
    options = options_from_table(data.get("model", {}), f"{path} [model]")
    values = {}
    for k, v in data.get("parameters", {}).items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{path} [parameters]: {k} = {v!r} must be a finite number")
        values[k] = float(v)
    tables = {}
    for k, v in data.get("tables", {}).items():
        if not isinstance(v, list) or not all(isinstance(x, (int, float)) for x in v):
            raise ConfigError(f"{path} [tables]: {k} must be a list of numbers")
        tables[k] = [float(x) for x in v]
    return options, values, tables
