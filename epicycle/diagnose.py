"""``epicycle diagnose FILE``: the benchmark pipeline on a measured signal.

This module is the diagnosis's model-aware layer (gearbox files, the line catalogue);
the signal processing it calls is :mod:`epicycle.dsp`, which knows nothing of the model
(``tests/test_layers.py`` keeps it so).

Two kinds of machine:

* a fixed-axis bearing (inner race on the shaft, outer race fixed: the CWRU rig):
  ``--bearing NAME`` or ``--geometry D_BALL D_PITCH N`` and the shaft speed (``--rpm`` or
  the file's);
* a planetary gearbox (``--gearbox SCENARIO.toml``, or ``--teeth ZS ZP ZR --bearing NAME
  --planets N``): the planet-bearing and gear-tooth families of
  :func:`epicycle.lines.planetary_specs`, for a signal measured in the carrier frame
  (carrier IAS, a sensor on the carrier) or in the fixed frame (a housing sensor),
  ``--frame carrier|fixed``; the speed from ``--carrier-rpm`` or ``--input-rpm`` (sun),
  else from an epicycle result file's own frequencies, else from the scenario's
  operating point.

Each family is scored and its presence decided by :func:`epicycle.dsp.bands.assess_faults`
(the rule is in that module's docstring); ``--reference HEALTHY_FILE`` fits the linear
prediction on a healthy record of the same machine (the benchmark method).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from epicycle.dsp.bands import DETECTION_DB, LINE_DB, MEDIAN_BINS, FaultSpec, assess_faults, lines_on
from epicycle.dsp.io import read_signal, resolve
from epicycle.dsp.peaks import check_resolution
from epicycle.dsp.pipeline import benchmark
from epicycle.kinematics import CATALOGUE, bearing_frequencies

BEARINGS = CATALOGUE  # (ball diameter, pitch diameter, balls), shared with the model


def fixed_axis_specs(fr: float, bf) -> list:
    """Families of a fixed-axis bearing with the inner race turning at ``fr`` (Hz).

    Inner race: ``k BPFI +/- l fr`` (required: the defect turns through the load zone)
    and ``+/- FTF``; outer race (fixed, in the load zone): ``k BPFO`` with the cage-rate
    lines ``l FTF`` and sidebands ``+/- l FTF`` that a ball set of unequal balls produces
    (``BPFO = n_b FTF`` exactly) and the shaft-rate sidebands a load that varies with the
    shaft (unbalance, misalignment) puts on them; ball: ``k 2 BSF +/- l FTF`` (required: the ball carries
    its defect round with the cage); the three with their half-order lines (period
    doubling); cage: ``k FTF``; shaft harmonics as a reference.
    """
    top = 4 * bf.bpfi + 3 * fr
    return [FaultSpec("inner", bf.bpfi, fr, 4, 2, extra=((bf.cage, 1, False),), required=True,
                      half_orders=True),
            FaultSpec("outer", bf.bpfo, 0.0, 4, 0, extra=((bf.cage, 4, True), (fr, 2, False)),
                      half_orders=True),
            FaultSpec("ball", bf.bsf2, bf.cage, 4, 2, required=True, half_orders=True),
            FaultSpec("cage", bf.cage, 0.0, 4, 0),
            FaultSpec("shaft", fr, 0.0, max(int(top / fr), 1), 0, reference=True, slip=False)]


class PlanetaryMachine(NamedTuple):
    """The planetary gearbox being diagnosed: its kinematic frequencies (Hz), planets,
    description, the fixed sensor's window width (rad: the scenario's first
    ``[[sensors]]`` entry, else :data:`epicycle.kinematics.SENSOR_WIDTH`) and the planet
    bearing's balls; with ``--gearbox`` its loaded scenario (read once: the severity's
    calibration runs it)."""

    frequencies: dict
    planets: int
    description: str
    sensor_width: float
    n_balls: int
    scenario: object = None


def planetary_kinematics(path, meas, *, gearbox, teeth, bearing, geometry, planets,
                         input_rpm, carrier_rpm) -> PlanetaryMachine:
    """The :class:`PlanetaryMachine` of the arguments and the record ``meas``."""
    from epicycle.kinematics import carrier_speed_for_outer_race, gear_speeds, planetary_frequencies
    if input_rpm is not None and carrier_rpm is not None:
        raise ValueError("give --input-rpm or --carrier-rpm, not both")
    for name, v in (("input-rpm", input_rpm), ("carrier-rpm", carrier_rpm)):
        if v is not None and not (v == v and 0 < v < 1e6):
            raise ValueError(f"--{name} {v!r} must be a positive speed below 1e6 rpm")
    from epicycle.kinematics import SENSOR_WIDTH
    f_scenario = sc = None
    width = SENSOR_WIDTH
    if gearbox is not None:
        from epicycle.simulation import scenario as scn
        sc = scn.load(gearbox)
        g = sc.data["gearbox"]
        zs, zp, zr = g["z_sun"], g["z_planet"], g["z_ring"]
        geo = sc.geometry
        d_ball, d_pitch, n_balls, alpha = geo.d_ball, geo.d_pitch, geo.n_balls, geo.contact_angle
        n_planets = sc.planets
        if planets is not None and planets != n_planets:
            raise ValueError(f"--planets {planets} contradicts {gearbox} (planets = {n_planets})")
        stated = sc.data["bearing"].get("catalogue")
        if bearing is not None and bearing != stated:
            raise ValueError(f"--bearing {bearing} contradicts {gearbox} (bearing.catalogue = "
                             f"{stated!r}); drop --bearing or give the gearbox's")
        rec = getattr(meas, "scenario", None)   # an epicycle result states its gearbox
        if rec:
            for sec, k in (("gearbox", "z_sun"), ("gearbox", "z_planet"), ("gearbox", "z_ring"),
                           ("bearing", "catalogue"), ("model", "planets")):
                a, b = rec.get(sec, {}).get(k), sc.data.get(sec, {}).get(k)
                if a is not None and a != b:
                    raise ValueError(f"{path} was recorded on a gearbox with {sec}.{k} = {a!r}; "
                                     f"--gearbox {gearbox} says {b!r}")
        omega_c = carrier_speed_for_outer_race(sc.data["operating"]["outer_race_speed"], zp, zr)
        f_scenario = omega_c / (2 * 3.141592653589793)
        desc = f"gearbox of {gearbox}"
        from epicycle.lines import sensor_width
        width = sensor_width(sc.data)
    else:
        if teeth is None:
            raise ValueError("a planetary diagnosis needs --gearbox SCENARIO.toml, or --teeth ZS ZP "
                             "ZR with --bearing (or --geometry) and --planets")
        check_teeth(teeth, planets)
        check_bearing_given(bearing, geometry, "--teeth needs the planet bearing")
        zs, zp, zr = teeth
        d_ball, d_pitch, n_balls = geometry if geometry is not None else _catalogue(bearing)
        alpha = 0.0
        n_planets = planets
        desc = f"planetary {zs}/{zp}/{zr}, {planets} planets"
    stated = None
    if meas.frequencies is not None:
        stated = meas.frequencies["f_c"]
    f_c = None
    if carrier_rpm is not None:
        f_c = carrier_rpm / 60.0
    elif input_rpm is not None:
        f_c = input_rpm / 60.0 / gear_speeds(1.0, zs, zp, zr).sun
    if f_c is not None and stated is not None and abs(f_c - stated) > 1e-6 * stated:
        raise ValueError(f"the speed given (carrier {60 * f_c:g} rpm) contradicts the file {path}, "
                         f"recorded at carrier {60 * stated:g} rpm")
    f_c = f_c if f_c is not None else stated if stated is not None else f_scenario
    if f_c is None:
        raise ValueError(f"{path} does not state the speed; give --carrier-rpm or --input-rpm")
    freqs = planetary_frequencies(f_c, zr, zp, d_ball, d_pitch, int(n_balls), alpha, z_sun=zs)
    return PlanetaryMachine(freqs.as_dict(), n_planets, desc, width, int(n_balls), sc)


def _check_args(*, path, fs, rpm, geometry, tolerance, threshold_db, line_db, planets, frame,
                band, figures, reference, input_rpm, carrier_rpm):
    """Every argument of :func:`diagnose` against its rule, before any file is read."""
    def number(name, v, low, high, rule, low_closed=False):
        if v is None:
            return
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and v <= high and (
            v >= low if low_closed else v > low)
        if not ok:
            raise ValueError(f"--{name} {v!r} {rule}")

    number("fs", fs, 0, 1e9, "must be a sampling rate in (0, 1e9] Hz")
    number("rpm", rpm, 0, 1e6, "must be a shaft speed in (0, 1e6] rpm")
    number("input-rpm", input_rpm, 0, 1e6, "must be a speed in (0, 1e6] rpm")
    number("carrier-rpm", carrier_rpm, 0, 1e6, "must be a speed in (0, 1e6] rpm")
    number("tolerance", tolerance, 0, 0.2, "must be a relative slip tolerance in (0, 0.2]")
    number("threshold-db", threshold_db, 0, 100, "must be a score threshold in [0, 100] dB",
           low_closed=True)
    number("line-db", line_db, 0, 100, "must be a line threshold in (0, 100] dB")
    if planets is not None and (isinstance(planets, bool) or not isinstance(planets, int)
                                or not 1 <= planets <= 64):
        raise ValueError(f"--planets {planets!r} must be an integer in 1..64")
    if frame not in ("carrier", "fixed"):
        raise ValueError(f"--frame {frame!r} must be 'carrier' or 'fixed'")
    if band not in ("default", "emd", "kurtogram", None):
        raise ValueError(f"--band {band!r} must be 'emd', 'kurtogram' or 'none'")
    if geometry is not None:
        try:
            d_ball, d_pitch, n_balls = (float(x) for x in geometry)
        except (TypeError, ValueError):
            raise ValueError(f"--geometry {' '.join(map(str, geometry))}: give three numbers, "
                             "D_BALL D_PITCH N_BALLS (e.g. 7.94 39.04 9)") from None
        if not (0 < d_ball < d_pitch < 1e6) or not (n_balls.is_integer() and 3 <= n_balls <= 100):
            raise ValueError(f"--geometry {' '.join(map(str, geometry))}: needs 0 < D_BALL < "
                             "D_PITCH (one length unit) and a whole number of balls in 3..100")
        geometry = (d_ball, d_pitch, int(n_balls))
    from epicycle.files import check_input_file, check_output_folder
    check_input_file(path, what="signal file")
    if reference is not None:
        check_input_file(reference, what="--reference")
    if figures:
        check_output_folder(figures, flag="--figures")
    return geometry


def _catalogue(bearing):
    if bearing not in BEARINGS:
        raise ValueError(f"--bearing {bearing!r} unknown; known: {sorted(BEARINGS)} (or give "
                         "--geometry D_BALL D_PITCH N_BALLS)")
    return BEARINGS[bearing]


REFERENCE_LINE_DB = 12.0
"""The line threshold when a healthy reference is given, dB.  The reference rule (a line
must also stand 6 dB above the healthy record) then removes the lines of the healthy
machine, so the threshold only guards against noise: 12 dB is 4 x the local median
amplitude, which a Rayleigh-distributed noise amplitude exceeds with probability
``exp(-ln 2 x 16) = 1.5e-5`` per bin.  Without a reference, :data:`LINE_DB` (20 dB) also
guards against lines of mechanisms outside the families (CWRU record 130: 16 dB lines at
1.5 BPFO)."""


class RawSpectra(tuple):
    """``(record, reference)``: the raw amplitude spectra of a record and its reference on
    one grid, with their power spectra and pair noise (:attr:`powers`) computed once for
    every stage that reads them (the reference-level check, the model-matched order test,
    the model-matched test and its severity)."""

    def __new__(cls, record, reference):
        return super().__new__(cls, (record, reference))

    @functools.cached_property
    def powers(self):
        """``(p_rec, p_ref, noise, levels)``: both power spectra and
        :func:`epicycle.dsp.linepower.pair_noise` of them (``parts=True``)."""
        from epicycle.dsp.linepower import pair_noise
        p, r = self[0] ** 2, self[1] ** 2
        noise, levels = pair_noise(p, r, parts=True)
        return p, r, noise, levels


def raw_spectra(x, h, fs) -> RawSpectra:
    """The record ``x``'s and its reference ``h``'s raw amplitude spectra, both on the
    record's grid (a reference whose length differs, within 1 %, evaluated at the
    record's frequencies: :func:`epicycle.dsp.envelope.amplitude_spectrum`'s ``grid_n``;
    every stage reading them compares bin with bin)."""
    from epicycle.dsp.envelope import amplitude_spectrum
    x = np.asarray(x, dtype=float)
    return RawSpectra(amplitude_spectrum(x, fs=fs)[1],
                      amplitude_spectrum(np.asarray(h, dtype=float), fs=fs, grid_n=x.size)[1])


def _powers(raw):
    """:attr:`RawSpectra.powers` of ``raw`` (a :class:`RawSpectra` or a plain pair)."""
    return (raw if isinstance(raw, RawSpectra) else RawSpectra(*raw)).powers


def check_reference(path, meas, reference, rmeas, fs) -> None:
    """A healthy reference is a claim about the same machine: another record (not the
    record itself) at the same sampling rate, of the same length within 1 %, and, where
    both files state them, at the same operating point of the same gearbox and bearing."""
    if Path(path).resolve() == Path(reference).resolve():
        raise ValueError(f"--reference {reference} is the record itself: give a healthy record "
                         "of the same machine")
    resolve(fs, rmeas.fs, "fs", reference)
    n, m = meas.signal.size, rmeas.signal.size
    if n == m and np.array_equal(meas.signal, rmeas.signal):
        raise ValueError(f"--reference {reference} holds the same samples as {path}: a copy of the "
                         "record is no healthy reference")
    if abs(n - m) > 0.01 * n:
        raise ValueError(f"--reference {reference} has {m} samples, {path} {n}: a reference of the "
                         "same length (within 1 %) is needed, so that both spectra have one grid")
    if meas.frequencies and rmeas.frequencies:
        a, b = meas.frequencies.get("f_c"), rmeas.frequencies.get("f_c")
        if a and b and abs(a - b) > 1e-6 * a:
            raise ValueError(f"--reference {reference} was recorded at carrier {60 * b:g} rpm, "
                             f"{path} at {60 * a:g} rpm: a reference at the same operating point "
                             "is needed")
    if meas.scenario and rmeas.scenario:
        for sec, keys in (("gearbox", ("z_sun", "z_planet", "z_ring")),
                          ("bearing", ("catalogue", "d_ball", "d_pitch", "n_balls")),
                          ("model", ("planets",)), ("operating", ("load_torque",))):
            for k in keys:
                a = meas.scenario.get(sec, {}).get(k)
                b = rmeas.scenario.get(sec, {}).get(k)
                if a != b:
                    raise ValueError(f"--reference {reference} states {sec}.{k} = {b!r}, {path} "
                                     f"{a!r}: a reference of the same machine and operating "
                                     "point is needed")


LEVEL_TOLERANCE = 1.2
"""How far (a factor in power) a planetary record's mesh lines may stand from its
reference's before the reference is refused (:func:`check_reference_level`): 10 % less
load reads 1.22-1.36, the sweep's 0.3 ring crack moves the side sensor's 1.10 (at 5
standard deviations; docs/results.md item 19), and a heavier crack more, so 1.15 would
leave a fault's record 5 % from being refused."""
LEVEL_Z = 3.0
"""... and by how many standard deviations of the ratio's log, both needed."""


def check_reference_level(x, h, fs, freqs, reference, raw=None) -> None:
    """A planetary record's reference must be the machine at the record's load: the
    record's and the reference's power at the strongest of the mesh's lines
    (:func:`epicycle.kinematics.mesh_lines_hz`: ``m f_mesh + j f_c``, ``|j| <= 3``,
    below ``fs / 2``; :func:`epicycle.dsp.linepower.level_ratio_at`, the
    :data:`~epicycle.dsp.linepower.LEVEL_LINES` strongest of both spectra together) may
    differ by at most :data:`LEVEL_TOLERANCE` either way unless within :data:`LEVEL_Z`
    standard deviations of the ratio's log (the noise's, or the lines' own scatter where
    larger: a load moves the mesh's lines together, a fault moves some).  Otherwise a
    one-line error: every rule that reads the record over its reference takes a
    difference of load or of sensor gain for a fault.  Measured before it was taken
    (docs/results.md, "what present means", item 19): the sweep's 50 rad/s twin at 80 N m
    against the same machine at 72 N m, 1.15-1.36, refused in 24 of 27 trials (3 kept at
    -10 dB on the sensors: 1.15-1.16 at 2.1-2.5 deviations); every fault record of the
    detection sweep and the held-out gearbox against its twin, -10 to +10 dB, 1602
    trials: none refused (beyond 1.2 only at 2.1 deviations or fewer, where a fault
    takes one strong line; consistently at most 1.10, a ring crack on the side
    sensor).  ``raw``: the two signals' :class:`RawSpectra` on the record's grid
    (:func:`raw_spectra`), where the diagnosis has them; otherwise computed here."""
    from epicycle.dsp.linepower import level_ratio_at
    from epicycle.kinematics import mesh_lines_hz
    if raw is None:
        raw = raw_spectra(x, h, fs)
    p, r, noise, _ = _powers(raw)
    df = fs / x.size   # the record's grid: numpy.fft.rfftfreq(x.size, 1 / fs)
    bins = [int(round(v / df)) for v in mesh_lines_hz(freqs["f_mesh"], freqs["f_c"], fs / 2.0)]
    ratio, sd, used = level_ratio_at(p, r, noise, bins)
    if not used or not math.isfinite(sd):
        return
    dev = abs(math.log(ratio)) / sd if sd > 0 else math.inf
    if abs(math.log(ratio)) > math.log(LEVEL_TOLERANCE) and dev > LEVEL_Z:
        raise ValueError(
            f"--reference {reference}: the mesh's {len(used)} strongest lines (m f_mesh + j "
            f"f_c, |j| <= 3) stand {ratio:.3g} times as strong in the record as in the "
            f"reference ({dev:.1f} standard deviations); the rule: within a factor "
            f"{LEVEL_TOLERANCE:g} either way, since a reference at another load or sensor gain "
            "reads as a fault (give a healthy record at the record's load, or "
            "--any-reference-level to read it anyway)")


def default_steps(planetary: bool) -> dict:
    """Pipeline steps by machine, as measured (docs/results.md): a fixed-axis bearing,
    LP + MED + EMD (the paper's pipeline; on the CWRU records the kurtogram misranks 222
    and marks inner present on 130); a planetary gearbox, LP + envelope (on the simulated
    carrier IAS and housing sensor at 0 dB SNR, MED and EMD lose the spalls' lines)."""
    return {"med": not planetary, "band": None if planetary else "emd"}


def check_mode(*, gearbox, teeth, bearing, geometry, planets, rpm, input_rpm, carrier_rpm,
               frame):
    """The arguments each kind of diagnosis needs, and none of another kind's: a partial
    or contradictory set is refused naming the argument (no silent default).

    * fixed-axis bearing: ``--bearing`` or ``--geometry``, the speed ``--rpm`` (or the
      file's); none of ``--planets``, ``--input-rpm``, ``--carrier-rpm``, ``--frame``;
    * planetary with ``--teeth``: ``--bearing`` or ``--geometry`` and ``--planets``, teeth
      and planets that assemble (:func:`epicycle.kinematics.arrangement_problems`, the
      scenario's own rules);
    * planetary with ``--gearbox``: the file states the gearbox, the bearing and the
      planets; ``--teeth`` and ``--geometry`` are refused, ``--bearing`` and
      ``--planets`` must agree with it (checked when it is read).
    """
    if gearbox is not None and teeth is not None:
        raise ValueError("give --gearbox SCENARIO.toml or --teeth ZS ZP ZR, not both")
    if bearing is not None and geometry is not None:
        raise ValueError("give --bearing NAME or --geometry D_BALL D_PITCH N, not both")
    planetary = gearbox is not None or teeth is not None
    if not planetary:
        for flag, v in (("--planets", planets), ("--input-rpm", input_rpm),
                        ("--carrier-rpm", carrier_rpm), ("--frame", frame)):
            if v is not None:
                raise ValueError(f"{flag} is an argument of a planetary diagnosis: give "
                                 "--gearbox SCENARIO.toml or --teeth ZS ZP ZR (with --bearing "
                                 "and --planets) too")
        check_bearing_given(bearing, geometry, "a fixed-axis diagnosis needs the bearing")
        return False
    if gearbox is not None:
        if geometry is not None:
            raise ValueError(f"--geometry: {gearbox} states the planet bearing; drop --geometry")
        return True
    check_bearing_given(bearing, geometry, "--teeth needs the planet bearing")
    check_teeth(teeth, planets)
    return True


def check_bearing_given(bearing, geometry, what: str) -> None:
    """No silent default bearing: ``--bearing`` or ``--geometry`` must be given."""
    if bearing is None and geometry is None:
        raise ValueError(f"{what}: --bearing NAME ({sorted(BEARINGS)}) or --geometry D_BALL "
                         "D_PITCH N_BALLS")


def check_teeth(teeth, planets) -> None:
    """``--teeth ZS ZP ZR`` and ``--planets N`` through the scenario's own assembly rules
    (:func:`epicycle.kinematics.arrangement_problems`)."""
    from epicycle.kinematics import arrangement_problems
    if planets is None:
        raise ValueError("--teeth needs --planets N (the number of planets)")
    zs, zp, zr = teeth
    for name, z in (("ZS", zs), ("ZP", zp), ("ZR", zr)):
        if z < 3:
            raise ValueError(f"--teeth {name} = {z} must be a tooth number >= 3")
    if planets < 1:
        raise ValueError(f"--planets {planets} must be >= 1")
    for what, value, rule in arrangement_problems(zs, zp, zr, planets):
        if what == "planets":
            raise ValueError(f"--planets {planets} on a {zs}/{zp}/{zr} gearbox: {rule}")
        name = {"z_ring": "ZR", "z_sun + z_ring": "ZS + ZR"}.get(what, what)
        both = f" / --planets {planets}" if what == "z_sun + z_ring" else ""
        raise ValueError(f"--teeth {zs} {zp} {zr}{both}: {name} = {value} "
                         + rule.replace("z_sun + 2 z_planet", "ZS + 2 ZP"))


def check_bandwidth(faults, fs: float, tolerance: float, *, flag: str = "the record") -> None:
    """Refuse a sampling rate whose Nyquist frequency lies below a candidate family's
    fundamental (with its slip tolerance): that family could not be read at all, and a
    family left out without a word would be a silent truncation of the diagnosis.
    Named by the highest fundamental, with the rate it needs."""
    top = max(faults, key=lambda f: f.frequency)
    reach = top.frequency * (1 + tolerance)
    if reach >= fs / 2:
        raise ValueError(f"{flag}: fs = {fs:g} Hz puts the Nyquist frequency at {fs / 2:g} Hz, "
                         f"below the fundamental of family {top.name} ({top.frequency:.4g} Hz, "
                         f"+{tolerance:g} slip); every family's fundamental must lie below "
                         f"fs / 2: a sampling rate above {2 * reach:.5g} Hz")


def diagnose(path, *, channel=None, fs=None, rpm=None, bearing=None, geometry=None,
             band="default", med=None, tolerance=0.02, threshold_db=DETECTION_DB,
             line_db=None, figures=None, gearbox=None, teeth=None, planets=None,
             input_rpm=None, carrier_rpm=None, frame=None, reference=None,
             reference_channel=None, severity=False, calibration_channel=None, matched=False,
             level_check=True, progress=True):
    """Run the pipeline on a file, score the candidate faults and say which are present.

    ``band`` (``"emd"``, ``"kurtogram"``, None) and ``med`` default to
    :func:`default_steps`; ``line_db`` to :data:`LINE_DB`, or :data:`REFERENCE_LINE_DB`
    with a ``reference``; ``frame`` (planetary) to ``"carrier"``.  Which arguments each
    kind of machine needs: :func:`check_mode`.  A ``reference`` must be another record
    of the same machine at the same operating point, sampling rate and length
    (:func:`check_reference`; for a planetary record, with ``level_check``, its mesh
    lines at the record's level, :func:`check_reference_level`); the record must
    resolve the lines it is read at
    (:func:`epicycle.dsp.peaks.check_resolution`).  With ``severity`` (a planetary
    diagnosis with ``gearbox``), each present entry gains a ``severity`` estimate
    (:mod:`epicycle.severity`: simulated at the record's operating point on
    ``calibration_channel``, cached; ``progress`` reports the runs on stderr).  With
    ``matched`` (a planetary diagnosis with ``gearbox`` and ``reference``), where no
    family is present by its lines the tooth faults are also tested against the
    simulator's prediction of their power (:func:`_matched`; the output's ``matched``
    lists the tests).  Returns a dict (the ``--json`` output).
    """
    geometry = _check_args(path=path, fs=fs, rpm=rpm, geometry=geometry, tolerance=tolerance,
                           threshold_db=threshold_db, line_db=line_db, planets=planets,
                           frame=frame or "carrier", band=band, figures=figures,
                           reference=reference, input_rpm=input_rpm, carrier_rpm=carrier_rpm)
    planetary = check_mode(gearbox=gearbox, teeth=teeth, bearing=bearing, geometry=geometry,
                           planets=planets, rpm=rpm, input_rpm=input_rpm,
                           carrier_rpm=carrier_rpm, frame=frame)
    frame = frame or "carrier"
    if severity and not (planetary and gearbox is not None):
        raise ValueError("--severity needs --gearbox SCENARIO.toml: the size is read against "
                         "that machine simulated at the record's operating point")
    if matched and not (planetary and gearbox is not None and reference is not None):
        raise ValueError("--matched needs --gearbox SCENARIO.toml and --reference HEALTHY: the "
                         "test reads the record less its reference against that machine "
                         "simulated at the record's operating point")
    if calibration_channel is not None and not (severity or matched):
        raise ValueError(f"--calibration-channel {calibration_channel!r} is used only with "
                         "--severity or --matched")
    if line_db is None:
        line_db = REFERENCE_LINE_DB if reference is not None else LINE_DB
    meas = read_signal(path, channel=channel)
    fs = resolve(fs, meas.fs, "fs", path)
    rmeas = raw = None
    if reference is not None:
        rmeas = read_signal(reference, channel=reference_channel or meas.channel)
        check_reference(path, meas, reference, rmeas, fs)
    if planetary:
        if rpm is not None:
            raise ValueError("--rpm is the shaft speed of a fixed-axis bearing; for a planetary "
                             "gearbox give --carrier-rpm or --input-rpm")
        freqs, n_planets, machine, width, n_balls, gear_sc = planetary_kinematics(
            path, meas, gearbox=gearbox, teeth=teeth, bearing=bearing, geometry=geometry,
            planets=planets, input_rpm=input_rpm, carrier_rpm=carrier_rpm)
        from epicycle.lines import diagnosis_families
        families = {f.name: f for f in diagnosis_families(freqs, n_planets, n_balls, frame=frame,
                                                          sensor_width=width)}
        if rmeas is not None:   # the record's and the reference's own lines (assess_families)
            raw = raw_spectra(meas.signal, rmeas.signal, fs)
            if level_check:
                check_reference_level(meas.signal, rmeas.signal, fs, freqs, reference, raw)
        faults = [f.spec for f in families.values()]
        if severity:
            from epicycle.severity import calibration_channel as _channel
            sev_channel = _channel(gear_sc.data, meas.channel, calibration_channel, frame)
        characteristic = {k: freqs[k] for k in ("f_c", "f_o_c", "f_cg_c", "bpfi_c", "bpfo_c",
                                                "bsf2_c", "f_s_c", "f_mesh")}
        spacing, spacing_name = freqs["f_cg_c"], "f_cg^c, the cage sidebands"
        speed = {"carrier_rpm": 60 * freqs["f_c"]}
        if frame == "fixed":
            from epicycle.kinematics import window_harmonics
            speed["transfer_window"] = {"width_rad": width,
                                        "carrier_harmonics": list(window_harmonics(width))}
    else:
        rpm = resolve(rpm, meas.rpm, "rpm", path)
        d_ball, d_pitch, n_balls = geometry if geometry is not None else _catalogue(bearing)
        fr = rpm / 60.0
        bf = bearing_frequencies(d_ball, d_pitch, int(n_balls), f_inner=fr, f_outer=0.0)
        faults = fixed_axis_specs(fr, bf)
        families = {}
        characteristic = {"bpfi": bf.bpfi, "bpfo": bf.bpfo, "bsf2": bf.bsf2, "ftf": bf.cage,
                          "shaft": fr}
        spacing, spacing_name = bf.cage, "FTF, the cage sidebands"
        speed = {"rpm": rpm}
        machine = "fixed-axis bearing"
    steps = default_steps(planetary)
    if band != "default":
        steps["band"] = band
    if med is not None:
        steps["med"] = bool(med)
    check_resolution(meas.signal.size, fs, spacing, spacing_name, flag=str(path))
    check_bandwidth(faults, fs, tolerance, flag=str(path))
    ref = ref_spec = None
    if reference is not None:
        ref = rmeas.signal
        rres = benchmark(ref, fs=fs, lp=True, reference=ref, **steps)
        ref_spec = (rres.frequencies, rres.squared_spectrum)
    res = benchmark(meas.signal, fs=fs, lp=True, reference=ref, **steps)
    kw = dict(tolerance=tolerance, threshold_db=threshold_db, line_db=line_db,
              reference=ref_spec)
    matched_out = order_out = member_out = check_out = None
    members = {}
    if families:
        ranking = assess_families(res.frequencies, res.squared_spectrum, families, raw=raw,
                                  **kw)
        if matched and raw is not None:
            order_out, check_out, matched_out, member_out, members = _model_stages(
                ranking, families, raw, gear_sc, freqs["f_c"], fs, meas.signal.size,
                meas.channel, calibration_channel, frame, progress)
    else:
        ranking = assess_faults(res.frequencies, res.squared_spectrum, faults, **kw)
    band = steps["band"]
    specs = {f.name: f for f in faults}

    def line(b):
        return {"hz": round(b.peak_hz, 4), "k": b.k, "modulation": b.mod, "l": b.l,
                "ratio_db": round(b.ratio_db, 2)}

    out = {
        "file": str(path), "channel": meas.channel, "fs": fs, **speed, "machine": machine,
        "frame": frame if planetary else "fixed-axis", "band": band, "med": steps["med"],
        "reference": None if reference is None else str(reference),
        "detection_threshold_db": threshold_db, "line_threshold_db": line_db,
        "tolerance": tolerance, "characteristic_hz": characteristic,
        "ranking": _ranking(ranking, specs, families, line,
                            res.frequencies[1] - res.frequencies[0], members),
        "timings_s": {k: round(v, 3) for k, v in res.timings.items()},
    }
    if matched_out is not None:
        out["matched"] = matched_out
    if order_out:
        out["matched_order"] = order_out
    if check_out:
        out["model_check"] = check_out
    if member_out:
        out["member_test"] = member_out
    out["present"] = list(dict.fromkeys(r["fault"] for r in out["ranking"] if r["present"]))
    if severity:
        _severities(out, ranking, families, res, raw, steps, gear_sc, freqs["f_c"], fs,
                    meas.signal.size, sev_channel, progress, members)
    if figures:
        from epicycle.dsp.plots import plot_envelope_spectrum, plot_pipeline
        folder = Path(figures)
        folder.mkdir(parents=True, exist_ok=True)
        stem = Path(path).stem
        shown = [specs[r["family"]] for r in out["ranking"][:4]]
        out["figures"] = [
            str(plot_pipeline(res, folder / f"{stem}_pipeline.png", max_time_s=0.5)),
            str(plot_envelope_spectrum(res.frequencies, res.squared_spectrum, shown,
                                       ranking=ranking, title=f"{stem}: squared envelope spectrum",
                                       path=folder / f"{stem}_envelope.png",
                                       unit="squared-envelope amplitude"))]
    return out


def _model_stages(ranking, families, raw, sc, f_c, fs, n, record_channel, given, frame,
                  progress):
    """The model-matched stages of ``--matched``, in their order, on the line tests'
    ``ranking`` (changed in place): the order of a present waviness
    (:func:`_matched_order`), the model check of what the lines found
    (:func:`_matched_check`), the model-matched test where nothing but weak or
    unconfirmed evidence is present (:func:`_matched`) and the member of a shared family
    (:func:`_matched_members`).  Returns ``(matched_order, model_check, matched,
    member_test, members)`` (the output's fields; ``matched`` None where it did not
    run)."""
    args = (ranking, families, raw, sc, f_c, fs, n, record_channel, given, frame, progress)
    order_out = _matched_order(*args)
    check_out, unconfirmed = _matched_check(*args)
    matched_out = None
    if all(_weak(a, families) or a.fault in unconfirmed for a in ranking if a.present):
        matched_out = _matched(*args, own_z=unconfirmed)
    member_out, members = _matched_members(*args)
    return order_out, check_out, matched_out, member_out, members


ONE_SIDED = True
"""The model-matched test reads a quiet bin of the reference against the noise floor
(:func:`epicycle.dsp.linepower.matched_power_test`'s ``one_sided``; measured against the
two-sided statistic in docs/results.md, "what present means", item 14)."""
MATCHED_P = 1e-2
"""False-alarm probability of the model-matched stage as a whole (:func:`_matched`: the
best of its few tests, run only where nothing but weak evidence is present by its
lines; the line tests' 1e-6 is for the ~90 families and orders each record is read
for).  Measured on the detection sweep's healthy twins (540 trials: 3 speeds, the IAS
and two sensors, -10/0/+10 dB, 20 noise realisations): the statistics' spread 0.92-1.13,
the best of the three tests above 2.71 (this threshold) in 0, 3 and 5 of 180 trials
(IAS, top, side sensor), above 3.40 (the threshold of 1e-3) in 0, 1 and 2; a 0.3 ring
crack at 50-70 rad/s on the IAS at 0 dB stands 3.3-3.4 on average, found in about 50 %
of trials at 3.40 and 75 % at 2.71.  With the one-sided statistic (:data:`ONE_SIDED`, the
same 540 twin trials, before its level check): spreads 0.89-1.19, the best above 2.71 in
3, 3 and 4 of 180; in the detection sweep with the check, 4 of 270 twin trials named a
tooth crack and the 0.3 ring crack was found in 0.97 (docs/results.md, item 14)."""


def _weak(a, families) -> bool:
    """A present entry the model-matched stage may weigh against its template: found in
    the raw spectrum, of a family without impacts, and weak evidence there (one order of
    a searched kind, whose many line sets can fit another fault's lines, or a verdict of
    the harmonic sum alone)."""
    fam = families.get(a.fault)
    return (a.spectrum == "raw" and fam is not None and not fam.impacts
            and (fam.searched or a.by_comb))


def _template_test(sc, fam, kind, p_rec, p_ref, noise, levels, *, fs, n, f_c, channel,
                   progress, size=None, carry=False):
    """``(template, z, bins)``: the simulator's template of ``kind`` in ``fam``
    (:func:`epicycle.severity.template`, cached) against the record's power ``p_rec``
    less its reference's ``p_ref`` (:func:`epicycle.dsp.linepower.matched_power_test`
    with their ``noise`` and ``levels``); a ValueError naming why where it cannot be run
    (the kind's or the scenario's rule, a spectrum of another length)."""
    from epicycle.dsp.linepower import matched_power_test
    from epicycle.severity import template
    t = template(sc, fam, kind, fs=fs, n=n, f_c=f_c, channel=channel, progress=progress,
                 size=size, carry=carry)
    if t[0].shape != p_rec.shape:
        raise ValueError(f"the template run's spectrum has {t[0].size} bins, the record's "
                         f"{p_rec.size}")
    z, k = matched_power_test(p_rec, p_ref, t[0], t[1], noise=noise, one_sided=ONE_SIDED,
                              levels=levels)
    return t, z, k


def _explained(t, p_rec, p_ref, noise, levels):
    """``(share, changes, scale)``: of the record's strongest changes over its reference,
    the share where the template ``t`` (:func:`_template_test`'s) puts power
    (:func:`~epicycle.dsp.linepower.explained_changes`), the template read at the
    record's size where that is larger than its own: its change times the least-squares
    scale of the record's change over it (:func:`~epicycle.dsp.linepower.matched_scale`,
    ``scale``), when that scale is above 1.  A template of the kind's middle size
    predicts lines only as strong as its own; a fault several times stronger puts its
    pattern's weaker lines over the noise too, and those are among the record's
    strongest changes.  Measured before it was taken (docs/results.md "Tooth cracks
    with the geometric mesh"): a 0.3 constant-loss sun crack on the geometric mesh on
    the top sensor at 0 dB, whose template (depth ratio 0.6) read z = 99.9 at a scale of
    31, put power at 0 of the record's 20 strongest changes at its own size and at 18
    of them at the record's; the case the share was built to refuse (the inner spall's
    template on an 8 um outer waviness on the housing sensors, z = 20-28) reads a scale
    of 0.001 and is refused as before.  Never scaled down: a weaker fault than the
    template changes fewer bins, where the template's own size already predicts
    power."""
    from epicycle.dsp.linepower import explained_changes, matched_scale
    a = matched_scale(p_rec, p_ref, t[0], t[1], noise=noise, one_sided=ONE_SIDED,
                      levels=levels)[0]
    scale = max(float(a), 1.0)
    share, n_changes = explained_changes(p_rec, p_ref, scale * t[0], t[1], noise=noise,
                                         levels=levels)
    return share, n_changes, scale


def _claimable(z, thr, t, p_rec, p_ref, noise, levels):
    """``(ok, share)``: the best test's statistic ``z`` passes ``thr`` and its template
    ``t`` (:func:`_template_test`'s) puts power at
    :data:`~epicycle.dsp.linepower.EXPLAINED` or more of the record's strongest changes
    over its reference, read at the record's size (:func:`_explained`; ``share`` None
    where there are too few changes to tell, or where ``z`` does not pass)."""
    from epicycle.dsp.linepower import EXPLAINED
    if z <= thr:
        return False, None
    share, _, _ = _explained(t, p_rec, p_ref, noise, levels)
    return share is None or share >= EXPLAINED, share


ORDER_CANDIDATES = 3
"""Beside a present order, how many of its kind's best-scoring other orders the
model-matched order test (:func:`_matched_order`) simulates."""


def _matched_order(ranking, families, raw, sc, f_c, fs, n, record_channel, given, frame,
                   progress):
    """The order of a present waviness by the model-matched test (``--matched``): the
    lines of a strong distributed fault stand dense on a housing sensor, and neighbouring
    orders' combs and sub-lattices (order 28 on every other line of 14, or 20 and 22 on
    its mixing products) read as well as or better than the true one's, so a line score
    picks among them by little (docs/results.md, "what present means", item 20).  For
    each kind with a present order: that order, the :data:`ORDER_CANDIDATES`
    best-scoring others of the kind (present or not) and the divisors of these among the
    kind's orders (a sub-lattice's: 14 beside 28) are each simulated at the record's
    operating point (:func:`epicycle.severity.template`, cached) and tested against the
    record less its reference (:func:`epicycle.dsp.linepower.matched_power_test`); the
    best passing the normal quantile of :data:`MATCHED_P` over the number of tests and
    explaining the record's strongest changes (:func:`~epicycle.dsp.linepower.explained_changes`)
    becomes the kind's one present order (its lines as assessed), the others not
    claimed.  Where none passes, the line verdict stands.  Returns what was tested (the
    output's ``matched_order``), empty where no order is present."""
    from scipy.stats import norm

    from epicycle.severity import calibration_channel
    by_kind = {}
    for a in ranking:
        fam = families.get(a.fault)
        if fam is not None and fam.searched:
            by_kind.setdefault(fam.kinds[0], []).append(a)
    kinds = {k: v for k, v in by_kind.items() if any(a.present for a in v)}
    if not kinds:
        return {}
    try:
        channel = calibration_channel(sc.data, record_channel, given, frame)
    except ValueError as exc:
        return {"reason": f"not run: {exc}"}
    p_rec, p_ref, noise, levels = _powers(raw)
    out = {}
    for kind, orders in kinds.items():
        present = [a for a in orders if a.present]
        others = sorted((a for a in orders if not a.present), key=lambda a: a.score,
                        reverse=True)[:ORDER_CANDIDATES]
        # and every order whose lines hold a candidate's (its divisors: order 14's lines
        # are at every multiple of 14, 28's at every other one of them)
        chosen = {a.fault for a in present + others}
        tried = {families[x].order for x in chosen} - {None}   # (odd ball waviness: merged)
        divisors = [a for a in orders if a.fault not in chosen and families[a.fault].order
                    and any(m % families[a.fault].order == 0 for m in tried)]
        tests, left, spectra = [], [], {}
        for a in present + others + divisors:
            fam = families[a.fault]
            try:
                t, z, _ = _template_test(sc, fam, kind, p_rec, p_ref, noise, levels, fs=fs,
                                         n=n, f_c=f_c, channel=channel, progress=progress)
            except ValueError as exc:
                left.append({"order": fam.order, "reason": str(exc)})
                continue
            tests.append({"family": a.fault, "order": fam.order, "z": round(z, 3),
                          "lines": bool(a.present)})
            spectra[a.fault] = t
        entry = {"tests": tests}
        if left:
            entry["left_out"] = left
        out[kind] = entry
        if not tests:
            continue
        thr = float(norm.isf(MATCHED_P / len(tests)))
        entry["threshold"] = round(thr, 3)
        best = max(tests, key=lambda t: t["z"])
        ok, share = _claimable(best["z"], thr, spectra[best["family"]], p_rec, p_ref, noise,
                               levels)
        if not ok:
            entry["chosen"] = None
            if share is not None:
                entry["refused"] = (f"order {best['order']} (z = {best['z']:.1f}) puts power "
                                    f"at {share:.0%} of the record's strongest changes")
            continue
        entry["chosen"] = best["order"]
        rest = ", ".join(f"{x['order']}: {x['z']:.1f}" for x in tests if x is not best)
        z_of = {x["family"]: x["z"] for x in tests}
        for a in orders:
            if a.fault == best["family"]:
                was = "" if a.present else f" (by its lines alone not present: {a.reason})"
                a.present = True
                a.reason = (f"the order by the model-matched test{was}: its simulation "
                            f"reads z = {best['z']:.1f}, above {thr:.2f}; the other orders "
                            f"tested {rest}")
            elif a.present:
                a.present = False
                a.reason = (f"{a.reason}; not the order by the model-matched test: order "
                            f"{best['order']}'s simulation reads z = {best['z']:.1f}, this "
                            f"one's {z_of.get(a.fault, float('nan')):.1f}")
    return out


SIZE_FLOOR = 0.5
"""A template's test counts only where the record's change reads at least this fraction
of the scale its kind's smallest calibrated fault would (:func:`_seen`)."""


def _seen(tt, thr, t, sc, fam, p_rec, p_ref, noise, levels, *, fs, n, f_c, channel,
          progress, carry=False):
    """None where the template test ``tt`` (``{"kind", "z"}``, its template ``t`` from
    :func:`_template_test`) sees its fault in the record, else why not: its statistic
    must pass ``thr`` and the record's change must be as large as the kind's smallest
    fault the model calibrates: the least-squares scale of the record's change over the
    template (:func:`epicycle.dsp.linepower.matched_scale`, 1 for a fault of the
    template's size) at least :data:`SIZE_FLOOR` of the scale the smallest size of the
    kind's :class:`SeveritySpec <epicycle.model.features.SeveritySpec>` grid reads on
    the same bins (its own calibration run, cached).  A statistic above the threshold
    is not enough: beside a strong fault of another kind, a template whose bins share a
    little of its power passes (an outer waviness of order 21 read z = 2.9 on a 0.3 ring
    crack at +10 dB on a housing sensor, at a scale of 1e-4 of its 8 um template, where
    the true faults' templates read 0.98-1.8; docs/results.md "what present means",
    item 22)."""
    from epicycle.dsp.linepower import matched_scale
    from epicycle.model import features
    from epicycle.severity import template
    if tt["z"] <= thr:
        return f"reads z = {tt['z']:.1f}, not above {thr:.2f}"
    a, _, _, project = matched_scale(p_rec, p_ref, t[0], t[1], noise=noise,
                                     one_sided=ONE_SIDED, levels=levels)
    tt["scale"] = round(a, 4)
    grid = features.get(tt["kind"]).severity_spec(sc.data).grid
    small = float(min(grid))
    if abs(small - t[2]) <= 1e-12 * abs(small):
        floor = 1.0
    else:
        try:
            ts = template(sc, fam, tt["kind"], fs=fs, n=n, f_c=f_c, channel=channel,
                          progress=progress, size=small, carry=carry)
        except ValueError:
            return None            # no smaller run: the statistic alone decides
        floor = project(ts[0] + ts[1])
    tt["floor"] = round(SIZE_FLOOR * floor, 4)
    if a >= SIZE_FLOOR * floor:
        return None
    return (f"reads z = {tt['z']:.1f} at a scale of {a:.2g} of its template, below "
            f"{SIZE_FLOOR:g} x the {floor:.2g} of its smallest calibrated size ({small:g})")


def _matched_check(ranking, families, raw, sc, f_c, fs, n, record_channel, given, frame,
                   progress):
    """The model check of what the line tests found (``--matched``): each entry present
    by its lines and not weak evidence (:func:`_weak`) is simulated (each member of a
    family several candidates share, else each kind of its family at the family's
    values; the kind's middle size, :func:`epicycle.severity.template`, cached; a kind
    the file's variant does not compile on the variant that carries it) and tested
    against the record less its reference
    (:func:`epicycle.dsp.linepower.matched_power_test`).  Where none of its
    :data:`MEMBER_REFINE` best statistics sees its fault (:func:`_seen`: above the
    normal quantile of :data:`MATCHED_P` over the number of its tests, and the record's
    change as large as the kind's smallest calibrated fault), the simulator's own
    version of that fault is not what the record gained: the entry is *unconfirmed*;
    beside a confirmed entry whose template explains the record it gives way, and
    otherwise the model-matched stage
    (:func:`_matched`) weighs it as it weighs weak evidence: it gives way where another
    template passes and explains the record's strongest changes, and stands otherwise.
    Why: a tooth crack's dense comb ``k f_o^c +/- m f_c`` on a housing sensor at +10 dB
    stands where a slipping bearing family's lines fall within their 2 % tolerance
    (``12 f_o^c = 95.5 Hz`` read as ``6 f_b^c = 95.1 Hz``), and ball waviness of order 6,
    a ball spall or an outer waviness were named present in place of the crack
    (docs/results.md, "what present means", item 22).  An entry whose kinds cannot be
    simulated is left as it is.  Returns ``(tested, unconfirmed)``: what was tested per
    entry (the output's ``model_check``) and ``{family: best statistic}`` of the
    unconfirmed."""
    from dataclasses import replace

    from scipy.stats import norm

    from epicycle.severity import calibration_channel
    strong = [a for a in ranking if a.present and a.fault in families
              and not _weak(a, families)]
    if not strong:
        return {}, {}
    try:
        channel = calibration_channel(sc.data, record_channel, given, frame)
    except ValueError as exc:
        return {a.fault: {"reason": f"not run: {exc}"} for a in strong}, {}
    p_rec, p_ref, noise, levels = _powers(raw)
    out, unconfirmed, confirmed = {}, {}, []
    for a in strong:
        fam = families[a.fault]
        tests, left, spectra = [], [], {}
        # a family several candidates share is checked by each member (the inner race's
        # spall and waviness at each order, as the member test weighs them), another by
        # each of its kinds at its values
        cands = ([(m[0], m[1], replace(fam, values=dict(m[3]))) for m in fam.members]
                 if len(fam.members) > 1 else [(k, fam.order, fam) for k in fam.kinds])
        for i, (kind, order, f) in enumerate(cands):
            try:
                t, z, _ = _template_test(sc, f, kind, p_rec, p_ref, noise, levels, fs=fs,
                                         n=n, f_c=f_c, channel=channel, progress=progress,
                                         carry=True)
            except ValueError as exc:
                left.append({"kind": kind, "order": order, "reason": str(exc)})
                continue
            tests.append({"kind": kind, "order": order, "template": {t[3]: t[2]},
                          "z": round(z, 3), "candidate": i})
            spectra[i] = (t, f)
        entry = {"tests": sorted(tests, key=lambda t: t["z"], reverse=True)}
        if left:
            entry["left_out"] = left
        out[a.fault] = entry
        if not tests:
            entry["confirmed"] = None
            continue
        thr = float(norm.isf(MATCHED_P / len(tests)))
        entry["threshold"] = round(thr, 3)
        # the best statistics first, as far as MEMBER_REFINE of them: the first whose
        # fault is seen confirms the entry (each reads its smallest size's run)
        best, why = None, None
        for tt in entry["tests"][:MEMBER_REFINE]:
            t, f = spectra[tt["candidate"]]
            why_ = _seen(tt, thr, t, sc, f, p_rec, p_ref, noise, levels, fs=fs, n=n,
                         f_c=f_c, channel=channel, progress=progress, carry=True)
            if why_ is None:
                best = tt
                break
            why = why if why is not None else (tt, why_)
            if tt["z"] <= thr:
                break
        entry["confirmed"] = best is not None
        if best is not None:
            confirmed.append((a, best, thr, spectra[best["candidate"]][0]))
        else:
            tt, why_ = why
            unconfirmed[a.fault] = tt["z"]
            what = tt["kind"] + (f" of order {tt['order']}" if tt["order"] is not None else "")
            a.reason = f"{a.reason}; unconfirmed by its simulation: {what} {why_}"
    # beside an entry its simulation confirms and whose template explains the record's
    # strongest changes over its reference (_claimable), an unconfirmed one gives way:
    # the record's change is that fault's, and the other's own fault is not seen
    for c, best, thr, t in sorted(confirmed, key=lambda x: x[1]["z"], reverse=True):
        ok, share = _claimable(best["z"], thr, t, p_rec, p_ref, noise, levels)
        out[c.fault]["explains"] = None if share is None else round(share, 3)
        if not ok:
            continue
        for a in strong:
            if a.fault in unconfirmed and a.present:
                a.present = False
                a.reason = (f"{a.reason}, beside {c.fault}, whose simulated {best['kind']} "
                            f"reads z = {best['z']:.1f} and explains the record's strongest "
                            "changes: the lines are that fault's")
                out[a.fault]["gave_way_to"] = c.fault
                del unconfirmed[a.fault]
        break
    return out, unconfirmed


def _matched(ranking, families, raw, sc, f_c, fs, n, record_channel, given, frame, progress,
             own_z=None):
    """The model-matched test (``--matched``), where no family is present by its lines
    but weak evidence (:func:`_weak`) or entries the model check left unconfirmed
    (:func:`_matched_check`; ``own_z``, their own templates' best statistics, which make
    them give way to a claimed template as an own test that does not pass does):
    for each family whose power spreads thinly over many harmonics (``FaultSpec.comb``,
    the tooth faults), each family with a kind that makes impacts (the spalls, whose
    lines a housing sensor can lose in the mesh's: docs/results.md, "what present
    means", item 18) and each searched order present as weak evidence, and each of their
    kinds with a :class:`SeveritySpec <epicycle.model.features.SeveritySpec>`, the
    simulator's prediction of what that fault adds to the record's raw power spectrum
    (:func:`epicycle.severity.template`: the gearbox at the record's carrier speed, rate
    and length, at the middle of the kind's calibration grid, cached) against the record
    less its reference (:func:`epicycle.dsp.linepower.matched_power_test`).  Claimed:
    the best test that passes the normal quantile of :data:`MATCHED_P` over the number
    of tests and puts power at :data:`~epicycle.dsp.linepower.EXPLAINED` or more of the
    record's strongest changes over its reference where there are
    :data:`~epicycle.dsp.linepower.CHANGE_MIN` or more of them
    (:func:`~epicycle.dsp.linepower.explained_changes`; a test refused so is reported).
    A weak entry gives way to it where every one of its confirming lines is where the
    template puts power (:func:`~epicycle.dsp.linepower.predicted_lines`) or where its
    own template's test does not pass; otherwise the matched verdict is not claimed
    beside it.  Measured before it was built (docs/results.md): a 0.3 planet crack on
    the carrier IAS at 0 dB, whose lines no line-based test finds, stands 6.8 standard
    deviations over the healthy record; a 0.15 crack 0.8-1.2, which no detector of its
    power can tell.  Returns what was tested (for the output's ``matched``), or None
    where nothing could be."""
    from scipy.stats import norm

    from epicycle.dsp.linepower import EXPLAINED, predicted_lines
    from epicycle.severity import calibration_channel
    try:
        channel = calibration_channel(sc.data, record_channel, given, frame)
    except ValueError as exc:
        return {"tests": [], "reason": f"not run: {exc}"}
    p_rec, p_ref, noise, levels = _powers(raw)
    tests, left, templates = [], [], {}
    # only the present orders of a searched kind (each kind's best-scoring others too
    # were measured and not kept: an inner waviness standing as weak evidence, whose
    # family this stage cannot simulate as a waviness, gave way to an outer waviness's
    # order; docs/results.md item 22)
    orders = {x.fault for x in ranking if x.present and x.fault in families
              and families[x.fault].searched}
    for fam in families.values():
        if fam.searched and fam.name not in orders:
            continue
        if not (fam.spec.comb or fam.impacts or fam.searched):
            continue
        for kind in fam.kinds:
            try:
                t, z, k = _template_test(sc, fam, kind, p_rec, p_ref, noise, levels, fs=fs,
                                         n=n, f_c=f_c, channel=channel, progress=progress)
            except ValueError as exc:
                left.append({"family": fam.name, "kind": kind, "reason": str(exc)})
                continue
            tests.append({"family": fam.name, "kind": kind, "z": round(z, 3), "bins": k,
                          "template": {t[3]: t[2]}})
            templates[(fam.name, kind)] = t
    if not tests:
        return {"tests": [], "left_out": left, "reason": "no template could be run"}
    thr = float(norm.isf(MATCHED_P / len(tests)))
    out = {"channel": channel, "threshold": round(thr, 3), "tests": tests}
    if left:
        out["left_out"] = left
    # the best test that passes and accounts for the record's strongest changes over its
    # reference (explained_changes): a template a test finds but that puts no power where
    # the record gains the most is another fault's
    # (the size floor of the model check, _seen, is not asked here: a family's template
    # can stand for a member it cannot simulate, the inner spall's for an inner
    # waviness, whose order the member test then reads; measured with it, an inner
    # waviness of 4 um on the sensors at 0 dB was lost to a ring crack, docs/results.md
    # item 22)
    best, refused = None, []
    for tt in sorted(tests, key=lambda t: t["z"], reverse=True):
        if tt["z"] <= thr:
            break
        t = templates[(tt["family"], tt["kind"])]
        share, n_changes, scale = _explained(t, p_rec, p_ref, noise, levels)
        tt["explains"] = {"share": None if share is None else round(share, 3),
                          "changes": n_changes, "at_scale": round(scale, 3)}
        if share is None or share >= EXPLAINED:
            best = tt
            break
        refused.append(tt)
    if refused:
        out["refused"] = (", ".join(f"{tt['family']} ({tt['kind']}, z = {tt['z']:.1f}) "
                                    f"puts power at {tt['explains']['share']:.0%}"
                                    for tt in refused)
                          + f" of the record's {refused[0]['explains']['changes']} strongest "
                          f"changes over its reference, fewer than {EXPLAINED:.0%}")
    if best is None:
        return out
    weak = [x for x in ranking if x.present]
    if weak:
        # weak evidence present by its lines (an order, a harmonic sum): where every one
        # of its confirming lines is where the template puts power, its lines are the
        # template fault's; otherwise the matched verdict is not claimed beside it
        t = templates[(best["family"], best["kind"])]
        df = fs / n
        # each weak entry's own templates' best statistic (the model check's for an
        # entry it left unconfirmed)
        own = dict(own_z or {})
        for tt in tests:
            own[tt["family"]] = max(own.get(tt["family"], -np.inf), tt["z"])

        def own_fails(x):   # its own simulated fault is not seen (untested: not known;
            # the model check's unconfirmed: not seen at its kind's smallest size either)
            return x.fault in (own_z or {}) or own.get(x.fault, np.inf) <= thr

        def explained(x):
            return all(predicted_lines(t[0], t[1], noise,
                                       [int(round(b.peak_hz / df)) for b in x.confirming]))
        kept = [x for x in weak if x.fault != best["family"]
                and not (own_fails(x) or explained(x))]
        if kept:
            out["not_claimed"] = (f"beside {', '.join(x.fault for x in kept)}, present by "
                                  "lines the template does not predict")
            return out
        for x in weak:
            if x.fault == best["family"]:
                continue
            x.present = False
            why = ("unconfirmed by its own simulation" if x.fault in (own_z or {}) else
                   f"its own template's test reads z = {own[x.fault]:.1f}, not above "
                   f"{thr:.2f}" if own_fails(x) else
                   "its lines are where the simulator's "
                   f"{best['kind']} ({best['family']}) puts power")
            x.reason = (f"{x.reason}; {why}, and the model-matched test finds "
                        f"{best['family']} ({best['kind']}, z = {best['z']:.1f})")
    a = next(x for x in ranking if x.fault == best["family"])
    a.present = True
    a.spectrum = "matched"
    a.reason = (f"the simulator's {best['kind']} at {best['template']} adds power that the "
                f"record less its reference shows: z = {best['z']:.1f} over {best['bins']} "
                f"bins, above {thr:.2f} (noise exceeds the best of {len(tests)} with "
                f"probability {MATCHED_P:g})")
    a.detail = {"kind": best["kind"], "z": best["z"], "threshold": round(thr, 3),
                "template": best["template"]}
    return out


MEMBER_NEAR = 0.8
"""The member test (:func:`_matched_members`) also tries at every other size of their
kind's calibration grid the members whose statistic at the kind's middle size is this
fraction of the best one's or more (those the middle size cannot tell from it): a
distributed fault's line pattern changes with its size (the contact's non-linearity),
so a template of the wrong size can favour a neighbouring order (an inner waviness of
order 14 and 4 um on the IAS at 0 dB read against templates of 8 um: 818 for order 14,
936-938 for 15-17, 821 for 18; at 4 um, 14 first; docs/results.md item 21) ..."""
MEMBER_REFINE = 6
"""... at most this many of them, the best first."""


def _matched_members(ranking, families, raw, sc, f_c, fs, n, record_channel, given, frame,
                     progress):
    """Which of a present family's members the record holds, by the model-matched test
    (``--matched``): a family's line positions can be those of several kinds or orders
    (:attr:`epicycle.lines.DiagnosisFamily.members`: an inner-race spall and inner
    waviness at every order, the inner race being fixed in the carrier; odd ball
    waviness at each odd order; an eccentric planet and a cracked planet tooth), which no
    line test tells apart.  Each member is simulated at the record's operating point at
    its kind's middle size (:func:`epicycle.severity.template`, cached) and tested
    against the record less its reference
    (:func:`epicycle.dsp.linepower.matched_power_test`); the :data:`MEMBER_REFINE` best
    are also tried at every other size of their kind's grid (the severity's own
    calibration runs), a kind the gearbox file's variant does not compile on the variant
    that carries it too (``carry``: the eccentric planet beside the detection sweep's
    kinds; the model-matched stage itself keeps to the file's variant, where the
    eccentric planet's template read z = 5.5 on a held-out healthy twin, a false alarm
    in 2 of 20 trials when it was tested there).  A family the model-matched stage
    found (:func:`_matched`, whose templates are of its kinds at the family's own
    values: no order) is weighed so too.  The best test, passing the normal quantile of
    :data:`MATCHED_P` over the number of tests and explaining the record's strongest
    changes (:func:`~epicycle.dsp.linepower.explained_changes`), names the entry's kind,
    order and location; otherwise, or where a kind could not be simulated at all, the
    family stays undecided (its ``kinds`` listed).  Returns ``(tested, chosen)``: what
    was tested per family (the output's ``member_test``) and ``{family: (kind, order,
    location, values)}`` for those decided."""
    from dataclasses import replace

    from scipy.stats import norm

    from epicycle.model import features
    from epicycle.severity import calibration_channel
    shared = [a for a in ranking if a.present and a.fault in families
              and len(families[a.fault].members) > 1]
    if not shared:
        return {}, {}
    try:
        channel = calibration_channel(sc.data, record_channel, given, frame)
    except ValueError as exc:
        return {a.fault: {"reason": f"not run: {exc}"} for a in shared}, {}
    p_rec, p_ref, noise, levels = _powers(raw)
    out, chosen = {}, {}
    for a in shared:
        fam = families[a.fault]
        tests, left, spectra = [], [], {}

        def run(i, size=None, fam=fam, tests=tests, left=left, spectra=spectra):
            kind, order, where, values = fam.members[i]
            try:
                t, z, _ = _template_test(sc, replace(fam, values=dict(values)), kind, p_rec,
                                         p_ref, noise, levels, fs=fs, n=n, f_c=f_c,
                                         channel=channel, progress=progress, size=size,
                                         carry=True)
            except ValueError as exc:
                left.append({"kind": kind, "order": order, "size": size, "reason": str(exc)})
                return
            tests.append({"kind": kind, "order": order, "fault": where,
                          "template": {t[3]: t[2]}, "z": round(z, 3), "member": i})
            spectra[(i, t[2])] = t

        for i in range(len(fam.members)):
            run(i)
        first = sorted(tests, key=lambda t: t["z"], reverse=True)
        near = [t for t in first if first[0]["z"] > 0 and t["z"] >= MEMBER_NEAR * first[0]["z"]]
        for tt in near[:MEMBER_REFINE]:
            kind = tt["kind"]
            spec = features.get(kind).severity_spec(sc.data)
            for size in spec.grid:
                if (tt["member"], float(size)) not in spectra:
                    run(tt["member"], float(size))
        entry = {"tests": sorted(tests, key=lambda t: t["z"], reverse=True)}
        if left:
            entry["left_out"] = left
        out[a.fault] = entry
        untested = sorted({m[0] for m in fam.members} - {t["kind"] for t in tests})
        if untested:
            entry["chosen"] = None
            entry["reason"] = f"undecided: {', '.join(untested)} could not be simulated"
            continue
        thr = float(norm.isf(MATCHED_P / len(tests)))
        entry["threshold"] = round(thr, 3)
        best = entry["tests"][0]
        ok, share = _claimable(best["z"], thr,
                               spectra[(best["member"], next(iter(best["template"].values())))],
                               p_rec, p_ref, noise, levels)
        if not ok:
            entry["chosen"] = None
            entry["reason"] = (f"undecided: no member's simulation reads above {thr:.2f}"
                               if share is None else
                               f"undecided: the best, {best['kind']}, puts power at "
                               f"{share:.0%} of the record's strongest changes")
            continue
        kind, order, where, values = fam.members[best["member"]]
        entry["chosen"] = {k: best[k] for k in ("kind", "order", "fault", "template", "z")}
        chosen[a.fault] = (kind, order, where, values)
        other = next((x for x in entry["tests"][1:] if (x["kind"], x["order"])
                      != (kind, order)), None)
        what = kind + (f" of order {order}" if order is not None else "")
        a.reason = (f"{a.reason}; by the model-matched member test {what} "
                    f"({', '.join(f'{k} {v:g}' for k, v in best['template'].items())}): "
                    f"z = {best['z']:.1f} of {len(tests)} tests above {thr:.2f}"
                    + (f", next {other['kind']}"
                       + (f" of order {other['order']}" if other["order"] is not None else "")
                       + f" {other['z']:.1f}" if other else ""))
    return out, chosen


def _severities(out, ranking, families, res, raw, steps, sc, f_c, fs, n, channel, progress,
                members=None):
    """Add ``severity`` to every present entry of ``out["ranking"]`` with a kind
    (:func:`epicycle.severity.estimate`): the record's line power at its confirming lines
    against calibration runs read through the same pipeline (the linear-prediction
    filter the diagnosis fitted, the same steps), in the spectrum the entry was found in
    (an entry of the raw spectrum: the amplitude spectrum of the signal itself); of a
    family the member test decided (``members``, :func:`_matched_members`), the member's
    kind at its values (its order)."""
    from dataclasses import replace

    from epicycle.dsp.envelope import amplitude_spectrum
    from epicycle.dsp.linepower import line_power
    from epicycle.severity import estimate
    by_name = {a.fault: a for a in ranking}
    model = res.lp.model if res.lp is not None else None

    def envelope_spectrum(x):
        lp = (lambda s: model.residual(s)) if model is not None else False
        r = benchmark(x, fs=fs, lp=lp, **steps)
        return r.frequencies, r.squared_spectrum

    def raw_spectrum(x):
        f, a, _ = amplitude_spectrum(x, fs=fs)
        return f, a

    for row in out["ranking"]:
        fam = families.get(row["family"])
        if not row["present"] or fam is None or not fam.kinds:
            continue
        a = by_name[row["family"]]
        kind = None
        if members and row["family"] in members:
            kind, _, _, values = members[row["family"]]
            fam = replace(fam, values=dict(values))
        if a.spectrum == "matched":
            row["severity"] = _matched_severity(a, fam, raw, sc, f_c, fs, n, channel,
                                                progress, kind)
            continue
        rec = [b.peak_hz for b in a.confirming]
        nominal = [b.centre_hz for b in a.confirming]
        in_raw = a.spectrum == "raw"
        spectrum = raw_spectrum if in_raw else envelope_spectrum
        power, var, n_lines = line_power(res.frequencies,
                                         raw[0] if in_raw else res.squared_spectrum, rec)

        def feature(x, nominal=nominal, spectrum=spectrum):
            return line_power(*spectrum(x), nominal)

        row["severity"] = estimate(sc, fam, signal_power=power, signal_variance=var,
                                   n_lines=n_lines, feature=feature, fs=fs, n=n, f_c=f_c,
                                   channel=channel, progress=progress, kind=kind)


def _matched_severity(a, fam, raw, sc, f_c, fs, n, channel, progress, kind=None):
    """The severity of a fault the model-matched stage found (it has no confirming lines
    to read): the record's change over its reference relative to the template's
    (:func:`epicycle.dsp.linepower.matched_scale`, on the bins and with the weights of the
    test that found it), against the same scale of each calibration run
    (:func:`epicycle.severity.estimate`, ``feature_name="template_scale"``): 1 at the
    template's size, 0 for the healthy run, between for the grid's other sizes.  ``kind``
    (default the matched test's): the kind to size, ``fam`` at its values."""
    from epicycle.dsp.envelope import amplitude_spectrum
    from epicycle.dsp.linepower import matched_scale
    from epicycle.severity import estimate, template
    kind = kind or a.detail["kind"]
    p_rec, p_ref, noise, levels = _powers(raw)
    change, healthy, _, _ = template(sc, fam, kind, fs=fs, n=n, f_c=f_c, channel=channel,
                                     progress=progress)
    scale, var, bins, project = matched_scale(p_rec, p_ref, change, healthy, noise=noise,
                                              one_sided=ONE_SIDED, levels=levels)

    def feature(x):
        return project(amplitude_spectrum(x, fs=fs)[1] ** 2), 0.0, bins

    return estimate(sc, fam, signal_power=scale, signal_variance=var, n_lines=bins,
                    feature=feature, fs=fs, n=n, f_c=f_c, channel=channel,
                    progress=progress, kind=kind, feature_name="template_scale")


def _line_bins(assessment, df, fam=None):
    """The bins of a family's lines: those it was scored at (peak and nominal), and with
    its registry record its catalogue line set, nominal and scaled by the slip its
    standing harmonics show."""
    bins = {int(round(b.peak_hz / df)) for b in assessment.bands}
    bins |= {int(round(b.centre_hz / df)) for b in assessment.bands}
    if fam is not None and fam.lines_hz:
        bins |= {int(round(v / df)) for v in fam.lines_hz}
        central = [b for b in assessment.confirming if b.mod == 0 and b.centre_hz > 0]
        if fam.spec.slip and central:
            beta = float(np.median([b.peak_hz / b.centre_hz for b in central]))
            bins |= {int(round(beta * v / df)) for v in fam.lines_hz}
    return bins


def _inside(a, bins, df) -> bool:
    """Whether every confirming line of ``a`` lies on ``bins``, at its peak or nominally."""
    return lines_on(a.confirming, bins, df, nominal=True)


def assess_families(f, amplitude, families: dict, *, reference=None, raw=None, **kw) -> list:
    """:func:`~epicycle.dsp.bands.assess_faults` over registry families
    (:func:`epicycle.lines.diagnosis_families`), in two stages, each in one or two spectra.

    1. The families of kinds without an unknown order (spalls, tooth cracks, eccentric
       gears, with the reference families) compete for the lines together, as one
       assessment.
    2. A kind searched over orders (waviness) is one family per order, and neighbouring
       orders share most of their lines, so they cannot compete with each other: each
       order is assessed with the families of stage 1 alone, and counts as present only
       if its confirming lines do not all lie on the lines of a family present in
       stage 1 (their evidence is that family's) nor, without a healthy reference, on
       the lines of a family that needs one (the healthy machine's own lines); and not
       beside a family present in stage 1 at all (parsimony: a localized fault's mixing
       products, which the catalogue does not list in full, stand where a waviness order
       has lines; measured on the loop's inner and ball spalls seen by the fixed sensor).
       Stage 1's verdicts are not changed by stage 2.  Of the orders of several kinds
       present, only the best-scoring kind's are kept (one distributed fault at a time:
       a strong one's mixing products stand where another kind's orders have lines;
       measured on ball waviness of order 14, which made an outer waviness of order 27
       present in 8 of 8 realisations on the carrier IAS).

    ``amplitude`` is the squared envelope spectrum.  ``raw = (amplitude, reference)``,
    the amplitude spectra of the record itself and of its healthy reference on the same
    frequencies: a distributed fault or a gear fault changes the signal's own lines (a
    waviness of order 14 on the outer race puts the strongest line of the carrier IAS at
    ``|14 f_o^c - 2 BPFI^c|``, 150 dB over the healthy record's, which the squared
    envelope of the prediction residual shows 30 dB down among mesh sidebands), so both
    stages are also run on the raw spectrum against the reference's, for the families
    that are not impulsive (:attr:`~epicycle.lines.DiagnosisFamily.impulsive`: a spall's
    power is in the envelope's modulation), with the harmonic-sum test.  The rule between
    the two spectra is :func:`_between`: a fault that makes impacts, present on the
    envelope, keeps the raw spectrum's claims out; otherwise what the raw spectrum shows
    present is taken (its entries say ``spectrum = "raw"``) and the envelope's other
    claims, its mixing products, are not.

    Returns the assessments, best score first (an order's as its own family).
    """
    f = np.asarray(f, dtype=float)
    df = f[1] - f[0]
    # a family of one kind at one or more orders is searched; one that a kind without an
    # order shares (an inner-race spall's lines are inner waviness's of any order) is not
    ordered = [fam for fam in families.values() if fam.searched]
    fixed = [fam for fam in families.values() if fam not in ordered]
    # no harmonic-sum test in the envelope (comb=False): in the envelope a spall's dense
    # mixing products pass it for most combs (measured: a ring crack's, beside every outer
    # spall)
    envelope = _stage(f, amplitude, families, fixed, ordered, reference, kw, df, raw=False)
    if raw is None:
        out = envelope
    else:
        a_raw, ref_raw = raw
        in_raw = _stage(f, a_raw, families, fixed, ordered, (f, ref_raw), kw, df, raw=True)
        out = _between(envelope, in_raw, families)
    out.sort(key=lambda r: r.score, reverse=True)
    return out


def _between(envelope: list, in_raw: list, families: dict) -> list:
    """The rule between the two spectra (:func:`assess_families`): one entry per family.

    * a present family with a kind that makes impacts (a spall; the inner race's family
      holds one) stands on the envelope: the envelope's verdicts are kept, and what the
      raw spectrum shows beside it is not claimed (a spall changes the signal's own lines
      too, and its impacts are what the envelope is for);
    * otherwise, a family the raw spectrum shows present is a fault of the signal's own
      lines (a distributed fault, a gear fault): the raw spectrum's verdicts are taken,
      and a family the envelope alone confirmed is not claimed beside them (measured: at
      +10 dB an outer waviness of order 14 makes envelope lines that the inner race's and
      other orders' families read as theirs, its mixing products; before this rule the
      raw spectrum was read only where the envelope confirmed nothing, and detection fell
      with SNR, 0.90 at 0 dB to 0.23 at +10 dB);
    * with nothing present in the raw spectrum, the envelope's verdicts stand.
    """
    env = {a.fault: a for a in envelope}
    raw = {a.fault: a for a in in_raw}
    impacts = [a for a in envelope if a.present and families.get(a.fault) is not None
               and families[a.fault].impacts]
    raw_present = [a for a in in_raw if a.present]
    out = []
    if impacts or not raw_present:
        for name, a in env.items():
            r = raw.get(name)
            if impacts and r is not None and r.present and not a.present:
                a.reason = (f"{a.reason}; its lines stand in the raw spectrum, but beside "
                            f"{impacts[0].fault}, whose impacts the envelope confirms, they "
                            "are not claimed")
            out.append(a)
        return out
    names = ", ".join(a.fault for a in raw_present)
    for name, a in env.items():
        r = raw.get(name)
        fam = families.get(name)
        if r is not None and (r.present or (not a.present and fam is not None
                                            and not fam.impulsive)):
            # present there, or its verdict there is the one that counts (why a family of
            # the signal's own lines is not claimed beside what the raw spectrum shows)
            out.append(r)
            continue
        if a.present:
            a.present = False
            a.reason = (f"confirmed by the envelope only, beside {names}, present in the raw "
                        "spectrum: a fault of the signal's own lines, whose mixing products "
                        "the envelope shows")
        out.append(a)
    # (every family is assessed in the envelope, so env holds every name the raw spectrum
    # has: the raw stage only skips some)
    return out


def _stage(f, amplitude, families, fixed, ordered, reference, kw, df, *, raw: bool) -> list:
    """Stages 1 and 2 of :func:`assess_families` in one spectrum (``raw``: the signal's
    own amplitude spectrum, where only the families that do not make impacts can be
    present and the harmonic-sum test is run), each entry tagged with its spectrum."""
    tag = "raw" if raw else "envelope"
    base_specs = [fam.spec for fam in fixed]
    cache: dict = {}
    first = assess_faults(f, amplitude, base_specs, reference=reference, metrics_cache=cache,
                          comb=raw, **kw)
    for a in first:
        a.spectrum = tag
        fam = families.get(a.fault)
        if raw and a.present and fam is not None and fam.impulsive:
            a.present = False
            a.reason = "its faults make impacts, which the envelope spectrum confirms"
    if not raw:
        _beside_impacts(first, families)
    present = [a for a in first if a.present]
    healthy = [] if reference is not None else [
        fam.spec.name for fam in fixed if fam.spec.needs_reference]
    healthy_bins = set()
    for a in first:
        if a.fault in healthy:
            healthy_bins |= _line_bins(a, df, families.get(a.fault))
    present_bins = {p.fault: _line_bins(p, df, families.get(p.fault)) for p in present}
    # a present family whose lines are the healthy machine's (needs_reference: the inner
    # race's k BPFI^c, the bearing's varying-compliance lines, which any change of its
    # stiffness raises, a wavy or odd-sized ball's too) is the least specific evidence: it
    # does not keep a searched order out by parsimony, and gives way to one present with
    # a higher score (measured: ball waviness of order 14 named the inner race in 5 of 6
    # realisations on the 8 s carrier IAS at 0 dB, its own family scoring 34 dB to 12)
    unspecific = {a.fault: a for a in present
                  if families.get(a.fault) is not None and families[a.fault].spec.needs_reference}
    # a family present by the harmonic-sum test alone (many weak lines on its comb) is
    # weak evidence too: it does not keep a searched order out, and gives way to an order
    # present with a higher score or in whose joint assessment it is no longer present
    # (its comb's lines were the order's, or the order's mixing products: measured, a ball
    # waviness of order 14 made the planet eccentricity's and the ring crack's tests pass
    # on the raw IAS, scoring 3 and 2 dB to the order's 41, and the sun crack's on one
    # unlisted 18 dB line)
    by_comb = {a.fault: a for a in present if a.by_comb and a.fault not in unspecific}
    specific_bins = {n: b for n, b in present_bins.items()
                     if n not in unspecific and n not in by_comb}
    displaced, orders, withdrawn = {}, {}, {}
    for fam in ordered:
        if raw and (fam.impulsive or not _may_stand(f, amplitude, reference[1], fam.spec,
                                                     cache, kw)):
            continue
        a, joint, beaten = _order(f, amplitude, base_specs, fam, reference, cache, kw, df,
                                  specific_bins, healthy_bins, raw_spectrum=raw,
                                  present={p.fault: p for p in present})
        for n in beaten:
            if a.present and (n not in withdrawn or withdrawn[n].score < a.score):
                withdrawn[n] = a
        if a.present and by_comb:
            kept = [n for n in by_comb if joint[n].present and by_comb[n].score >= a.score]
            if kept:
                a.present = False
                a.reason = (f"stands beside {', '.join(kept)}, present by its harmonic sum "
                            "with this order's lines left out of it, with a higher score")
            else:
                for n in by_comb:
                    displaced.setdefault(n, (a.fault, "comb"))
        if a.present and unspecific:
            inside = next((n for n in unspecific if _inside(a, present_bins[n], df)), None)
            weaker = [n for n, u in unspecific.items() if u.score < a.score]
            if inside is not None:
                a.present = False
                a.reason = f"its confirming lines are also {inside}'s, which is present"
            elif len(weaker) < len(unspecific):
                a.present = False
                a.reason = (f"stands beside {', '.join(unspecific)}, present with a higher "
                            "score")
            else:
                for n in weaker:
                    displaced.setdefault(n, (a.fault, "compliance"))
        a.spectrum = tag
        orders[fam.name] = a
    out = list(first) + list(orders.values())
    for n, (by, why) in displaced.items():
        if why == "comb":
            u = by_comb[n]
            u.reason = (f"{u.reason}; given way to {by}, a distributed fault present with a "
                        "higher score whose lines and mixing products its comb reads")
        else:
            u = unspecific[n]
            u.reason = (f"its lines (the healthy bearing's varying-compliance lines, which any "
                        f"change of its stiffness raises) are explained by {by}, present with "
                        "a higher score")
        u.present = False
    # one distributed fault at a time: beside the best present order of one kind, an order
    # of another kind is not claimed (a strong ball waviness of order 14 makes envelope
    # lines that an outer waviness of order 26-27 reads as its own: mixing products
    # outside either family's line set, which the line-set rule cannot catch)
    orders_present = sorted((a for a in out if a.present and families.get(a.fault) in ordered),
                            key=lambda a: a.score, reverse=True)
    if orders_present:
        best = orders_present[0]
        best_kind = families[best.fault].kinds
        for a in orders_present[1:]:
            if families[a.fault].kinds != best_kind:
                a.present = False
                a.reason = (f"stands beside {best.fault}, a distributed fault present with a "
                            "higher score: a second one is not claimed beside it (its lines "
                            "may be that fault's mixing)")
    # a searched order that explains a present family's lines, as that family explains
    # its own, and scores higher: that family is not claimed (its lines are the order's;
    # decided last, so that the order is one that stays present)
    for n, by in withdrawn.items():
        if not by.present:
            continue
        u = next(x for x in first if x.fault == n)
        u.present = False
        u.reason = (f"its confirming lines are also {by.fault}'s (on its lines or its "
                    "modulation's comb), as that family's are its own, and that family "
                    "scores higher: the lines are that fault's")
    return out


def _beside_impacts(first: list, families: dict) -> None:
    """Parsimony in the envelope: beside a present family with a kind that makes impacts,
    a present family with none and a lower score is not claimed.  A spall's impacts,
    modulated by its race's and its planet's rotations, make envelope lines beyond the
    ones its family lists (measured: an outer spall on the carrier IAS confirmed the
    planet's eccentricity on its 4th-6th harmonics, 0.5 Hz from the spall's own
    sidebands, in every realisation at 70 Hz and at +10 dB, the 1st-3rd not standing);
    the same rule as stage 2's for a searched order."""
    impacts = [a for a in first if a.present and families.get(a.fault) is not None
               and families[a.fault].impacts]
    if not impacts:
        return
    top = max(impacts, key=lambda a: a.score)
    for a in first:
        fam = families.get(a.fault)
        if a.present and fam is not None and not fam.impacts and a.score < top.score:
            a.present = False
            a.reason = (f"stands beside {top.fault}, present with a higher score, whose "
                        "impacts make envelope lines beyond its family's list: a second "
                        "fault is not claimed beside it")


def _may_stand(f, amplitude, ref, spec, cache, kw) -> bool:
    """Whether one of the family's harmonics stands ``line_db`` over its median and the
    reference's level there: without one it cannot be present (both of the rule's
    patterns need a standing harmonic), so its joint assessment is skipped (a cost, not a
    verdict: the raw spectrum's ~90 orders on a record that has none).  The metrics go
    into ``cache`` as :func:`~epicycle.dsp.bands.assess_faults` keys them."""
    from epicycle.dsp.bands import LINE_DB, REFERENCE_DB, band_metrics, rises_over
    tol = kw.get("tolerance", 0.02)
    key = (spec, tol, kw.get("median_width_hz"))
    if key not in cache:
        cache[key] = band_metrics(f, amplitude, spec, median_width_hz=kw.get("median_width_hz"),
                                  tolerance=tol if spec.slip else 0.0)
    line_db = kw.get("line_db", LINE_DB)
    return any(b.mod == 0 and b.ratio_db >= line_db
               and rises_over(b.peak, b.peak_hz, (f, ref), kw.get("reference_db", REFERENCE_DB))
               for b in cache[key])


def _order(f, amplitude, base_specs, fam, reference, cache, kw, df, present_bins,
           healthy_bins, raw_spectrum=False, present=None):
    """Stage 2 of :func:`assess_families` for one searched order in one spectrum: its
    assessment, the joint assessment's (by family) and the present families of stage 1
    that it beats (``present``: their assessments by name).

    An order whose confirming lines all lie on a present family's is not claimed beside
    it, unless that family's confirming lines lie on the order's too (its line set, or
    its modulation's comb as far as the comb runs: :func:`epicycle.dsp.bands.off_comb`),
    all but lines that would not make it present on their own
    (:func:`epicycle.dsp.bands.stands_alone`: one sideband of its third harmonic, 12 dB
    over the median, beside a cage comb of 64 harmonics, kept a ball spall against a
    ball waviness of order 14 scoring 34.6 dB to its 11.1; both first sidebands of one of
    its standing harmonics count, the harmonic shared: an outer spall's ``2 BPFO^c +/-
    f_o^c`` beside an outer waviness of order 7 whose harmonics took ``2 BPFO^c`` and
    ``BPFO^c -/+ f_o^c`` within the slip, at 50 rad/s on the fixed sensor), and the order scores
    higher: then the order stands and that family is beaten
    (measured: a ball waviness of order 14, 8 um at 70 rad/s, lines on the ball spall's
    catalogue at 7 and 14 times its fundamental, scoring 34.5 dB, and the spall's own
    lines on the waviness's cage comb of 64 harmonics and their sidebands, 9.6 dB: the
    spall was named in every realisation)."""
    from epicycle.dsp.bands import off_comb, stands_alone
    joint = {x.fault: x for x in assess_faults(f, amplitude, base_specs + [fam.spec],
                                               reference=reference, metrics_cache=cache,
                                               comb=raw_spectrum, **kw)}
    a = joint[fam.spec.name]
    beaten = []
    if a.present:
        by_all = [p for p, bins in present_bins.items() if _inside(a, bins, df)]
        mine = _line_bins(a, df, fam)
        for p in by_all:
            b = (present or {}).get(p)
            if b is None or b.score >= a.score:
                continue
            rest = [x for x in b.confirming if not lines_on([x], mine, df, nominal=True)]
            centres = [x.peak_hz for x in a.confirming if x.mod == 0]
            ref = kw.get("reference_db")
            left = off_comb(f, amplitude, rest, fam.spec, centres, reference=reference,
                            exclude={int(round(x.peak_hz / df)) for x in b.confirming},
                            **({"reference_db": ref} if ref is not None else {}))
            if not stands_alone(left, df, anchors={x.k for x in b.confirming if x.mod == 0}):
                beaten.append(p)
        by = next((p for p in by_all if p not in beaten), None)
        present_bins = {p: v for p, v in present_bins.items() if p not in beaten}
        if by is not None:
            a.present = False
            a.reason = (f"its confirming lines are also {by}'s, which is present: it cannot "
                        "be told beside it")
            beaten = []
        elif present_bins:
            # parsimony: beside a present localized fault, the lines of a searched order
            # may be that fault's mixing products, which the catalogue does not list in
            # full (docs/results.md: an independent line search explains 0.19-0.91 of a
            # spall's strong lines); not claimed as a second fault
            a.present = False
            a.reason = (f"stands beside {', '.join(present_bins)}, which is present: a "
                        "second, distributed fault is not claimed beside it (its lines may "
                        "be that fault's mixing)")
        elif healthy_bins and _inside(a, healthy_bins, df):
            a.present = False
            a.reason = ("its confirming lines are the healthy machine's too; give a healthy "
                        "reference to tell them apart")
    if not a.present:
        beaten = []
    return a, joint, beaten


RIVAL_CHANCE = 0.01
"""A rival explains a present entry's confirming lines at the record's resolution
(:func:`near_rivals`) only where lines placed at random would fall on its lines with
less than this probability: a family whose lines cover a spectrum densely "explains"
a few lines by chance, which is no evidence of anything."""


def near_rivals(confirming, fam, families: dict, df: float, *, chance: float = RIVAL_CHANCE,
                limit: int = 5, fmax: float | None = None) -> list:
    """The other fault families whose catalogue lines lie within one bin (``df``, Hz) of
    every one of a present entry's ``confirming`` lines (:class:`BandMetric`): at this
    record's resolution they explain the same evidence, though their lines differ in
    exact arithmetic (an odd ball waviness's ``l f_cg^c + m f_c`` and an eccentric planet's
    ``k f_o^c``, 0.018 Hz apart at the default gearbox; an 8 s record's bin is 0.125 Hz).

    The lines up to ``fmax`` (Hz; default :data:`epicycle.lines.FAMILY_FMAX`, how far the
    families' line sets reach) are judged, at least two of them: a line where a rival
    makes none is one it does not explain.  A rival counts only where the chance that
    lines placed at random near each of them would all fall within a bin of its lines is
    below ``chance`` (the product over the judged lines of the share of the +/-
    :data:`~epicycle.dsp.bands.MEDIAN_BINS` bins around each, the window of its local
    median, that lies within a bin of the rival's lines).  Families of the healthy
    machine, ``fam`` itself, and families naming the same location and kinds (another
    order of the same search) are left out; so are those already named as exact
    ``alternatives``.

    Returns at most ``limit`` dicts, the nearest first: ``family``, ``fault``, ``kind``,
    ``order``, ``lines`` (how many were judged), ``separation_hz`` (the largest distance
    between the entry's nominal line and the rival's, over the judged lines: 0 when the
    rival holds those very lines) and ``record_needed_s`` (``2 / separation_hz``: the record
    length at which that line pair is two bins apart; None for 0).
    """
    if not confirming or fam is None:
        return []
    if fmax is None:
        from epicycle.lines import FAMILY_FMAX as fmax
    peaks = np.array([b.peak_hz for b in confirming], dtype=float)
    nominal = np.array([b.centre_hz for b in confirming], dtype=float)
    judged = peaks <= fmax
    n = int(judged.sum())
    if n < 2:
        return []
    pk, nm = peaks[judged], nominal[judged]
    out = []
    for g in families.values():
        if g is fam or g.fault is None or not g.lines_hz:
            continue
        if (g.fault == fam.fault and g.kinds == fam.kinds) or g.fault in fam.alternatives:
            continue
        lines = np.unique(np.asarray(g.lines_hz, dtype=float))
        if lines.size < 2:
            continue
        j = np.clip(np.searchsorted(lines, pk), 1, lines.size - 1)
        near = np.where(np.abs(lines[j - 1] - pk) <= np.abs(lines[j] - pk), lines[j - 1],
                        lines[j])
        if np.any(np.abs(near - pk) > df):
            continue
        # the chance: each judged line's window of +/- MEDIAN_BINS bins, the share of it
        # within a bin of the rival's lines
        covered = np.unique(np.rint(lines / df).astype(np.int64)[:, None] + (-1, 0, 1))
        at = np.rint(pk / df).astype(np.int64)
        inside = (np.searchsorted(covered, at + MEDIAN_BINS, side="right")
                  - np.searchsorted(covered, at - MEDIAN_BINS, side="left"))
        if float(np.prod(inside / (2 * MEDIAN_BINS + 1))) >= chance:
            continue
        sep = float(np.max(np.abs(near - nm)))
        sep = 0.0 if sep < 1e-9 * max(1.0, float(np.max(nm))) else sep
        out.append({"family": g.name, "fault": g.fault, "kind": g.kinds[0],
                    "order": g.order, "lines": n, "separation_hz": round(sep, 6),
                    "record_needed_s": None if sep == 0.0 else round(2.0 / sep, 1)})
    # one entry per location and kind: its nearest family (a searched kind's best order)
    best = {}
    for r in sorted(out, key=lambda r: (r["separation_hz"], -r["lines"])):
        best.setdefault((r["fault"], r["kind"]), r)
    return sorted(best.values(), key=lambda r: (r["separation_hz"], -r["lines"]))[:limit]


def _ranking(ranking, specs, families, line, df, members=None) -> list:
    """The JSON ranking: one entry per family, each naming where the fault is
    (``fault``), its registry kind (``kind``; ``kinds`` when several kinds make the same
    lines; ``alternatives``: other locations whose kinds make the same lines) and, for a
    kind searched over orders, its ``order``: of one kind's orders only the best is kept
    (present first, then the score), the order estimate, with how many orders were
    searched (``orders_searched``); ``df`` the spectrum's bin width (Hz).  ``members``:
    the families the member test decided (:func:`_matched_members`), whose entry names
    the member's kind, order and location alone.  Present families first, then by
    score."""
    rows = []
    for r in ranking:
        fam = families.get(r.fault)
        row = {"fault": fam.fault if fam else r.fault, "family": r.fault,
               "kind": fam.kinds[0] if fam else None,
               "score": round(r.score, 3), "frequency_hz": round(r.frequency_hz, 4),
               "detected": r.detected, "present": r.present, "reason": r.reason,
               "spectrum": r.spectrum or "envelope",
               "confirming": [line(b) for b in r.confirming],
               "expected_hz": specs[r.fault].frequency}
        if fam and len(fam.kinds) > 1:
            row["kinds"] = list(fam.kinds)
        if fam and fam.alternatives:
            row["alternatives"] = list(fam.alternatives)
        if r.present and fam:
            near = near_rivals(r.confirming, fam, families, df)
            if near:
                row["near_rivals"] = near
        if r.detail:
            row["matched"] = dict(r.detail)
            row["kind"] = r.detail.get("kind", row["kind"])
        if fam and fam.order is not None:
            row["order"] = fam.order
        elif fam and fam.orders:
            row["orders"] = list(fam.orders)
        if members and r.fault in members:
            kind, order, where, _ = members[r.fault]
            row.update(kind=kind, fault=where)
            for k in ("kinds", "alternatives", "orders"):
                row.pop(k, None)
            if order is not None:
                row["order"] = order
        rows.append(row)
    def is_searched(row):
        fam = families.get(row["family"])
        return bool(fam and fam.searched)

    def rank(row):
        # present first; a named order before a merged set (odd ball waviness); then the
        # order whose confirming lines sit nearest their own positions, in whole bins (the
        # slip search lets a neighbouring order's comb reach the true order's lines:
        # |9 f_o^c - BPFI^c| is 0.4 Hz from |14 f_o^c - 2 BPFI^c|, 3 bins of an 8 s
        # record, within the 2 % slip of a 32 Hz line); then the order that confirms
        # more lines (order 28 of a ball waviness stands on every other line of order
        # 14's, a sub-lattice of them); then the score
        return (row["present"], "order" in row, -round(offsets.get(row["family"], 0.0)),
                len(row["confirming"]), row["score"])

    offsets = {}
    for r in ranking:
        central = [b for b in r.confirming if b.mod == 0] or r.confirming
        if central:
            offsets[r.fault] = float(np.mean([abs(b.peak_hz - b.centre_hz) for b in central])) \
                / df

    best, searched = {}, {}
    for row in rows:
        if not is_searched(row):
            continue
        key = (row["fault"], row["kind"])
        searched[key] = searched.get(key, 0) + len(families[row["family"]].orders)
        old = best.get(key)
        if old is None or rank(row) > rank(old):
            best[key] = row
    out = []
    for row in rows:
        if is_searched(row):
            key = (row["fault"], row["kind"])
            if best[key] is not row:
                continue
            row["orders_searched"] = searched[key]
        out.append(row)
    # best first: the present families, then by score
    out.sort(key=lambda r: (r["present"], r["score"]), reverse=True)
    return out
