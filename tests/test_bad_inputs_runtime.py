"""Bad inputs that the declarative corpus (test_bad_inputs.py) cannot express: environment
variables, damaged generated metadata and result files, flags that must take effect
before validation, overflowed records, hangs, and the sweep plot of a text axis.

Each asserts the status or exception, that the message names what to change, and that no
file was written where it should not be.
"""

from __future__ import annotations

import io
import json
import socket
import threading
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest

from epicycle.cli import main


def _run(argv):
    err, out = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out):
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = exc.code
    return rc, err.getvalue().strip()


def test_generated_dir_naming_a_file_is_refused_by_name(tmp_path, monkeypatch):
    f = tmp_path / "afile"
    f.write_text("x")
    monkeypatch.setenv("EPICYCLE_GENERATED_DIR", str(f))
    (tmp_path / "s.toml").write_text('base = "default"\n[simulation]\nduration = 0.01\n')
    rc, err = _run(["simulate", str(tmp_path / "s.toml"), "-o", str(tmp_path / "o.h5")])
    assert rc == 2 and len(err.splitlines()) == 1
    assert "EPICYCLE_GENERATED_DIR" in err and "not a folder" in err, err
    assert not (tmp_path / "o.h5").exists() and f.read_text() == "x"


def test_a_truncated_meta_json_is_named_with_the_way_out(tmp_path):
    from epicycle.codegen.cache import read_meta
    (tmp_path / "meta.json").write_text('{"module": "ep_x", "code_ha')
    with pytest.raises(ValueError) as exc:
        read_meta(tmp_path)
    msg = str(exc.value)
    assert "meta.json" in msg and "rebuild" in msg and "codegen/build.py" in msg


def test_damaged_result_metadata_is_a_problem_not_a_crash(tmp_path):
    """A point file whose checksum attribute is damaged is reported (and so recomputed by
    the runner, which serves the study and the sweeps), never a KeyError."""
    import h5py

    from epicycle.simulation.output import verify_result, write_result
    t = np.arange(100) / 1e3
    p = tmp_path / "r.h5"
    write_result(p, t=t, signals={"carrier_speed": (np.sin(t), "rad/s", "x")},
                 attrs={"fs": 1e3, "complete": True})
    import shutil
    q = tmp_path / "q.h5"
    shutil.copy(p, q)
    with h5py.File(p, "r+") as fh:
        fh.attrs["checksums"] = '{"time": '
    assert "not readable" in verify_result(p)
    with h5py.File(q, "r+") as fh:     # a dataset the checksums name is gone
        del fh["signals/carrier_speed"]
    problem = verify_result(q)
    assert problem is not None and "carrier_speed" in problem, problem


def test_allow_aliasing_takes_effect_before_validation(tmp_path):
    """fs below the aliasing rule is refused, and admitted by --allow-aliasing."""
    s = tmp_path / "s.toml"
    s.write_text('base = "default"\n[simulation]\nfs = 500.0\nduration = 0.2\nrun_in = 0.01\n'
                 'oversample = 1\n')
    rc, err = _run(["simulate", str(s), "-o", str(tmp_path / "a.h5"), "--quiet"])
    assert rc == 2 and "allow_aliasing" in err
    rc, err = _run(["simulate", str(s), "-o", str(tmp_path / "b.h5"), "--quiet",
                    "--allow-aliasing"])
    assert rc == 0, err
    assert (tmp_path / "b.h5").exists()


def test_a_record_with_an_overflowed_sample_is_never_complete(tmp_path, monkeypatch):
    """A non-finite recorded sample ends the run: the record goes to the partial file,
    marked incomplete, and the target is not written."""
    from epicycle.simulation import run
    from epicycle.simulation.output import read_attrs
    real = run.add_noise

    def overflow(signals, snr, seed):
        out = real(signals, snr, seed)
        x, *rest = out["carrier_speed"]
        x = np.array(x)
        x[3] = np.inf
        return {**out, "carrier_speed": (x, *rest)}
    monkeypatch.setattr(run, "add_noise", overflow)
    s = tmp_path / "s.toml"
    s.write_text('base = "default"\n[simulation]\nduration = 0.02\nrun_in = 0.01\n'
                 'noise_snr_db = 20.0\n')
    rc, err = _run(["simulate", str(s), "-o", str(tmp_path / "o.h5"), "--quiet"])
    assert rc == 2 and "non-finite" in err and "carrier_speed" in err, err
    assert not (tmp_path / "o.h5").exists()
    part = tmp_path / "o.partial.h5"
    assert part.exists() and read_attrs(part)["complete"] in (False, 0)


def test_a_scheduler_that_never_answers_ends_in_one_line(tmp_path, monkeypatch):
    """A port that accepts TCP and never speaks Dask: the client gives up after the
    stated time instead of hanging."""
    from epicycle.study import runner
    from epicycle.study.scenarios import build_scenarios
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held = []
    stop = threading.Event()

    def accept():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])   # accept, never answer
            except OSError:
                pass
    th = threading.Thread(target=accept, daemon=True)
    th.start()
    monkeypatch.setattr(runner, "SCHEDULER_TIMEOUT", 2.0)
    scen = [x for x in build_scenarios(duration=0.2, run_in=0.05) if x[0]["id"] == "healthy"]
    try:
        with pytest.raises(ValueError, match="no Dask scheduler answered within 2 s"):
            runner.run_study(scen, tmp_path / "r", scheduler=f"tcp://127.0.0.1:"
                             f"{srv.getsockname()[1]}", progress=False)
    finally:
        stop.set()
        th.join()
        for c in held:
            c.close()
        srv.close()


def test_a_text_axis_is_plotted_as_categories(tmp_path):
    from epicycle.study.sweep import plot
    rows = [{"faults[0].kind": k, "bpfo_c_db": v} for k, v in
            (("outer_spall", 20.0), ("inner_spall", 3.0))]
    spec = {"metric": "bpfo_c_db", "axes": ["faults[0].kind"], "mode": "product", "name": "t"}
    assert plot(spec, rows, tmp_path / "p.png").exists()


def test_a_sweep_does_not_replace_a_table_it_did_not_write(tmp_path):
    from epicycle.study.sweep import MARKER, check_outputs
    (tmp_path / "sweep.csv").write_text("mine\n")
    src = tmp_path / "s.toml"
    with pytest.raises(ValueError, match="--force"):
        check_outputs(tmp_path, str(src), force=False)
    check_outputs(tmp_path, str(src), force=True)
    (tmp_path / MARKER).write_text(str(src.resolve()) + "\n")
    check_outputs(tmp_path, str(src), force=False)   # its own table: replaced on a rerun
    assert json.dumps((tmp_path / "sweep.csv").read_text()) == json.dumps("mine\n")
