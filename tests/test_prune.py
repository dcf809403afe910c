"""``python codegen/build.py --prune``: only variants of older sources go, with their keys.

A generated folder is made by hand in a temporary directory (no compile): a variant the
current key of its own options is attached to (kept), one whose key is not (built from
older sources: removed), a damaged one (removed), a key pointing at a removed module, an
old runtime folder, and a file prune was not asked to touch (kept).
"""

import json

from epicycle.codegen import variants as build
from epicycle.codegen.cache import file_hashes, variant_hash
from epicycle.codegen.compile import runtime_name


def _variant(root, name, options, key=None):
    folder = root / name
    folder.mkdir()
    (folder / "meta.json").write_text(json.dumps({"module": name, "options": options,
                                                  "cse": True}))
    (folder / f"{name}_kernel.so").write_bytes(b"\0" * 100)
    if key is not None:
        (root / "keys").mkdir(exist_ok=True)
        (root / "keys" / f"{key}.json").write_text(json.dumps({"module": name}))
    return folder


def test_prune_removes_only_what_no_current_key_refers_to(tmp_path):
    opts = build.STANDARD_VARIANTS["healthy"].as_dict()
    key = variant_hash(opts, file_hashes(), cse=True)
    keep = _variant(tmp_path, "ep_current", opts, key)
    old = _variant(tmp_path, "ep_old", opts, "0" * 64)
    broken = tmp_path / "ep_broken"
    broken.mkdir()
    (broken / "meta.json").write_text("{not json")
    (tmp_path / f"{runtime_name()}").mkdir()
    (tmp_path / "epicycle_runtime_000000000000").mkdir()
    other = tmp_path / "notes.txt"
    other.write_text("mine")
    found = build.stale_variants(tmp_path)
    assert {p.name for p in found["variants"]} == {"ep_old", "ep_broken"}
    assert [p.stem for p in found["keys"]] == ["0" * 64]
    assert [p.name for p in found["runtimes"]] == ["epicycle_runtime_000000000000"]
    dry = build.prune(tmp_path, dry_run=True)
    assert dry["variants"] == 2 and old.exists() and broken.exists()
    r = build.prune(tmp_path)
    assert r["variants"] == 2 and r["keys"] == 1 and r["runtimes"] == 1 and r["bytes"] >= 100
    assert keep.exists() and not old.exists() and not broken.exists()
    assert (tmp_path / "keys" / f"{key}.json").exists()
    assert other.read_text() == "mine" and (tmp_path / runtime_name()).exists()
    assert build.prune(tmp_path)["variants"] == 0   # nothing left to remove
