"""Synthetic deployments: one device tracked through a field, what it records, and the truth.

``synthesise_deployment`` tracks one body with the batch tracker's single-body path
(:func:`sensorfish.tracking.track_body`: contact, exposures, turbulence), optionally adds a
hold in the release pipe before and the tailrace after (``[deployment]`` table),
and runs the instrument model on the result.

Contact impulses are instantaneous velocity jumps in the tracker. A real impact lasts about a
millisecond, and that is what an accelerometer sees, so each jump is spread as a half-sine
acceleration pulse of ``contact_duration`` centred on the step where it happened (the pulse
integrates to exactly the jump). Without this the instrument model would see no strike at all.

Resolvability of the truth (``resolvable`` and ``resolution`` columns of ``truth_events``).
The tracker logs contact *episodes* (a strike is the impact that opens one, a scrape an
episode >= ``scrape_duration``) and shear-exposure spans; not all of them leave a trace an
instrument can separate. Each truth event is judged on the **band-limited, noise-free
instrument reading** of its true specific force: the recording pipeline of the device
profile (anti-alias filter, decimation, clipping at the range) with noise, bias, gain
errors and quantisation removed. The rule (documented in ``docs/events.md``) uses the
detector's default thresholds, copied here as constants because this layer may not import
``sensorfish.events`` (a test checks they agree):

* strike — the largest local maximum of the reading's magnitude ``M`` within
  ``[t_peak - 1 ms, t_peak + 2.5 ms]`` (the pulse delayed by the filter) must reach
  ``STRIKE_THRESHOLD_G`` (``below_threshold``), its prominence must be at least
  ``STRIKE_MIN_PROMINENCE_G`` and ``STRIKE_ISOLATION_RATIO`` times the RMS of the
  high-passed magnitude in the flanking windows (``buried``: the impact does not stand out
  from the motion around it), and it
  must not share its maximum, or a contiguous clipped run, with a larger truth strike or
  lie closer than ``STRIKE_MIN_SEPARATION_S`` to one (``merged``: the recording shows the
  burst as one pulse; the larger unclipped in-band peak keeps the strike);
* scrape — the RMS of the high-passed reading over the episode must reach
  ``SCRAPE_ROUGHNESS_THRESHOLD_G`` (``too_smooth``), and the episode must last
  ``SCRAPE_MIN_DURATION_S`` (``too_short``: shorter sliding contact reads as the impact that
  opens it, whose pulse the detector masks);
* pressure nadir — the drop below the acclimation pressure must reach
  ``NADIR_RESOLUTION_LSB`` ADC steps of the pressure channel (``below_resolution``); its
  ``t_start``/``t_end`` span the contiguous stretch around the minimum where the true
  pressure stays within that resolution of it (the lowest pressure is not better defined);
* shear — always resolvable (the exposure is the tracker's strain rate; the detector sees
  the spin it causes).

``[deployment]`` keys (all optional): ``handling_turns`` (full turns about the body x axis
and then as many about the body y axis at the release point before the pipe hold, one turn a
second with the rate rising and falling smoothly, as a field crew turns a probe by hand before
it goes in: what lets a reconstruction fit the magnetometer's hard iron, which the heading of a
short passage rests on; default 0), ``pipe_duration`` (s, device held at rest at the release
point, e.g. in the release pipe), ``tailrace_duration`` (s, device carried on at its exit
velocity after leaving the field through an outlet, its spin and attitude evolving under the
same 6-DOF equations in still water moving with it; a device that left the domain any other
way is not extended), ``contact_duration`` (s, default 1e-3),
``release`` (particle index of the scenario's ``[release]`` draw to use, default 0),
``flow_error_rms`` (m/s, default 0) and ``flow_error_wavelength`` (m, default 4) with
``flow_error_seed`` (default the deployment's seed): the device is tracked through the
scenario's gridded field plus a smooth divergence-free perturbation of that RMS and scale
(:mod:`sensorfish.fields.perturbation`), a stand-in for the CFD error a real passage has,
while the field file itself stays the "CFD" a reconstruction is given. Without it the
model-only baseline of a reconstruction is exact by construction.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..io_utils import atomic_path
from .instrument import kinematics_from_states, load_profile, simulate_recording, specific_force_at
from .recording import Recording, write_recording_csv, write_recording_hdf5

STANDARD_GRAVITY = 9.80665
DEPLOYMENT_KEYS = {"handling_turns": "integer", "pipe_duration": "s", "tailrace_duration": "s", "contact_duration": "s",
                   "release": "index", "label": "text", "flow_error_rms": "m/s", "flow_error_wavelength": "m",
                   "flow_error_seed": "integer"}
TRUTH_EVENT_KINDS = {"strike": "strike", "scrape": "scrape", "shear": "shear", "pressure_nadir": "pressure_nadir"}

# Resolvability rule (module docstring): the event detector's defaults (sensorfish.events.config)
STRIKE_THRESHOLD_G = 20.0
STRIKE_ISOLATION_RATIO = 7.5
STRIKE_MIN_PROMINENCE_G = 20.0
STRIKE_MIN_SEPARATION_S = 0.002
STRIKE_BACKGROUND_WINDOW_S = 0.030
HIGHPASS_WINDOW_S = 0.004
SCRAPE_ROUGHNESS_THRESHOLD_G = 2.0
SCRAPE_MIN_DURATION_S = 0.030
NADIR_RESOLUTION_LSB = 2.0
# where the band-limited peak of a truth strike is looked for, relative to its truth peak time
PEAK_SEARCH_BEFORE_S = 1.0e-3
PEAK_SEARCH_AFTER_S = 2.5e-3


@dataclass(frozen=True)
class DeploymentSpec:
    handling_turns: int = 0
    pipe_duration: float = 0.0
    tailrace_duration: float = 0.0
    contact_duration: float = 1.0e-3
    release: int = 0
    label: str = ""
    flow_error_rms: float = 0.0
    flow_error_wavelength: float = 4.0
    flow_error_seed: int | None = None


def deployment_spec(scenario) -> DeploymentSpec:
    """The validated ``[deployment]`` table of a scenario."""
    values = scenario.raw.get("deployment", {})
    source = scenario.source
    for key, value in values.items():
        if key not in DEPLOYMENT_KEYS:
            raise InputError(f"{source}: [deployment] unknown key '{key}' (known: {', '.join(DEPLOYMENT_KEYS)})")
        if key == "label":
            if not isinstance(value, str):
                raise InputError(f"{source}: [deployment] label must be a string")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
            raise InputError(f"{source}: [deployment] {key} must be a non-negative number ({DEPLOYMENT_KEYS[key]}), "
                             f"got {value!r}")
    for key in ("release", "flow_error_seed", "handling_turns"):
        if key in values and int(values[key]) != values[key]:
            raise InputError(f"{source}: [deployment] {key} must be an integer")
    spec = DeploymentSpec(**values)
    if not spec.contact_duration > 0:
        raise InputError(f"{source}: [deployment] contact_duration must be > 0 s")
    if not spec.flow_error_wavelength > 0:
        raise InputError(f"{source}: [deployment] flow_error_wavelength must be > 0 m")
    if spec.flow_error_rms > 0 and scenario.field_description.get("kind") != "file":
        raise InputError(f"{source}: [deployment] flow_error_rms needs a gridded field ([field] kind = \"file\")")
    return spec


def _with_flow_error(scenario, spec: DeploymentSpec, seed: int):
    """The scenario with its field replaced by the perturbed "true" flow (module docstring)."""
    from ..fields.native import load_field
    from ..fields.perturbation import perturbed_field

    path = Path(scenario.field_description["path"])
    if not path.is_absolute():
        path = Path(scenario.source).parent / path
    error_seed = seed if spec.flow_error_seed is None else int(spec.flow_error_seed)
    truth_field = perturbed_field(load_field(path), spec.flow_error_rms, spec.flow_error_wavelength, error_seed)
    return dataclasses.replace(scenario, field=truth_field.to_flow_field())


@dataclass(frozen=True)
class Deployment:
    """A synthetic deployment: the recording, the true motion at the truth rate, and the true events."""

    recording: Recording
    truth: pd.DataFrame
    truth_events: pd.DataFrame
    status: str


def _spread_impulses(time, states, derivatives, contacts, contact_duration):
    """Add the contact velocity jumps to the body accelerations as half-sine pulses (module docstring)."""
    derivatives = derivatives.copy()
    if len(contacts) == 0 or len(time) < 3:
        return derivatives
    dt = np.diff(time)
    nu = states[:, 7:13]
    nu_dot = derivatives[:, 7:13]
    # what the smooth equations explain over each step (trapezoid), and the rest: the impulse
    jump = (nu[1:] - nu[:-1]) - 0.5 * (nu_dot[1:] + nu_dot[:-1]) * dt[:, None]
    in_contact = np.zeros(len(dt), dtype=bool)
    for start, end in zip(contacts["t_start_s"], contacts["t_end_s"]):
        in_contact |= (time[1:] >= start - 1e-12) & (time[:-1] <= end + 1e-12)
    half = 0.5 * max(contact_duration, float(np.median(dt)))
    for step in np.flatnonzero(in_contact):
        if not np.any(jump[step]):
            continue
        centre = 0.5 * (time[step] + time[step + 1])
        pulse = np.where(np.abs(time - centre) < half, np.cos(np.pi * (time - centre) / (2 * half)), 0.0)
        if not np.any(pulse):  # contact shorter than the grid: put it all on the two rows of the step
            pulse[step:step + 2] = 1.0
        # normalised with the same trapezoid rule the jump was measured with, so it integrates exactly
        derivatives[:, 7:13] += np.outer(pulse / np.trapezoid(pulse, time), jump[step])
    return derivatives


def _handling(state0, turns, rate):
    """States and derivatives of ``turns`` full turns about the body x axis and then as many
    about the body y axis, in place at ``state0``'s position, ending at its attitude (module
    docstring). Each axis takes ``turns`` seconds, ``theta = 2 pi turns (u - sin(2 pi u) / 2 pi)``
    with ``u`` the fraction of it done, so the rate rises from and falls to zero."""
    from scipy.spatial.transform import Rotation

    per_axis = max(2, int(round(turns * rate)))
    u = np.arange(per_axis) / per_axis
    mean_rate = 2.0 * np.pi  # rad/s: one turn a second
    angle = 2.0 * np.pi * turns * (u - np.sin(2.0 * np.pi * u) / (2.0 * np.pi))
    angle_rate = mean_rate * (1.0 - np.cos(2.0 * np.pi * u))
    angle_acceleration = mean_rate * (2.0 * np.pi / turns) * np.sin(2.0 * np.pi * u)
    # the body turned about its own axes is the release attitude turned by them first: the x
    # turns end at identity, so the y turns follow from the release attitude itself
    release = Rotation.from_quat(state0[3:7])
    states = np.repeat(state0[None, :], 2 * per_axis, axis=0)
    derivatives = np.zeros_like(states)
    states[:, 7:13] = 0.0
    for k, axis in enumerate(np.eye(3)[:2]):
        rows = slice(k * per_axis, (k + 1) * per_axis)
        states[rows, 3:7] = (release * Rotation.from_rotvec(np.outer(angle, axis))).as_quat()
        states[rows, 10:13] = np.outer(angle_rate, axis)
        derivatives[rows, 10:13] = np.outer(angle_acceleration, axis)
    return states, derivatives


def _tailrace(exit_state, exit_time, duration, rate, body, fluid):
    """``duration`` s of the body after its exit, carried by a uniform current at its exit
    velocity: (times, states, derivatives) at ``rate`` after ``exit_time``.

    The body keeps the rates it left with, and the water's damping and the hydrostatic moment
    of its offset centre of mass act on them as in the passage (the same 6-DOF equations,
    :func:`sensorfish.dynamics.simulate.simulate`): a probe spun up by a strike goes on spinning
    down in the tailrace. (Stopping it at the exit, as an earlier drift did, put an
    8 rev/s-to-rest step between two samples into the recording.) The current has no shear, so
    the body's slip at the exit is dropped; it moves on at its exit velocity but for its slow
    sinking or rising (the Sensor Fish, 42.1 g in 42.4 g of water, rises).
    """
    from ..dynamics.simulate import RunSettings, simulate
    from ..fields.analytic import uniform
    from ..physics.rotation import rotation_matrix

    n = max(2, int(round(duration * rate)))
    velocity_inertial = rotation_matrix(np.ascontiguousarray(exit_state[3:7])).T @ exit_state[7:10]
    run = simulate(body, fluid, uniform(velocity_inertial), exit_state,
                   RunSettings(duration=n / rate, method="dopri5", output_rate=rate))
    if run.status != "ok" or run.states.shape[0] != n + 1:
        raise InputError(f"the tailrace after the exit could not be integrated (status {run.status})")
    return exit_time + run.time[1:], run.states[1:], run.derivatives[1:]


def _extend(time, states, derivatives, pressure, pipe_duration, tailrace_duration, rate, gravity, density,
            handling_turns, body, fluid):
    """Turns by hand and a hold before the release (at the release pressure) and the tailrace after
    the exit (:func:`_tailrace`, pressure changing hydrostatically from the exit value)."""
    parts_t, parts_s, parts_d, parts_p = [], [], [], []
    g = float(np.linalg.norm(gravity))
    if handling_turns > 0:
        turned, turned_derivatives = _handling(states[0], handling_turns, rate)
        start = time[0] - pipe_duration - 2.0 * handling_turns
        parts_t.append(start + np.arange(turned.shape[0]) * (2.0 * handling_turns / turned.shape[0]))
        parts_s.append(turned)
        parts_d.append(turned_derivatives)
        parts_p.append(np.full(turned.shape[0], pressure[0]))
    if pipe_duration > 0:
        n = max(2, int(round(pipe_duration * rate)))
        t = time[0] - pipe_duration + np.arange(n) * (pipe_duration / n)
        hold = np.repeat(states[:1], n, axis=0)
        hold[:, 7:13] = 0.0
        parts_t.append(t)
        parts_s.append(hold)
        parts_d.append(np.zeros_like(hold))
        parts_p.append(np.full(n, pressure[0]))  # at rest at the release point
    parts_t.append(time)
    parts_s.append(states)
    parts_d.append(derivatives)
    parts_p.append(pressure)
    if tailrace_duration > 0:
        t, drift, derivatives_drift = _tailrace(states[-1], time[-1], tailrace_duration, rate, body, fluid)
        parts_t.append(t)
        parts_s.append(drift)
        parts_d.append(derivatives_drift)
        parts_p.append(pressure[-1] + density * g * (drift[:, 2] - states[-1, 2]))  # hydrostatic change only
    return (np.concatenate(parts_t), np.concatenate(parts_s), np.concatenate(parts_d), np.concatenate(parts_p))


def synthesise_deployment(scenario, seed: int = 0, profile=None) -> Deployment:
    """Track one device through the scenario's field and record it (see the module docstring)."""
    from ..tracking import track_body, tracking_config
    from ..tracking.releases import release_states

    spec = deployment_spec(scenario)
    if spec.flow_error_rms > 0:
        scenario = _with_flow_error(scenario, spec, seed)
    config = tracking_config(scenario)
    if "release" in scenario.raw:
        states0, times0, _ = release_states(config.release, scenario.field, seed, [spec.release])
        state0, t0 = states0[0], float(times0[0])
    else:
        state0, t0 = scenario.state0, 0.0
    track = track_body(scenario, state0=state0, t0=t0, config=config, seed=seed, particle=spec.release)
    if len(track.time) < 2:
        raise InputError(f"{scenario.source}: the device could not be tracked from its release point "
                         f"(status {track.status}); move the release out of the solids and inside the domain")
    exposure = config.exposure
    gravity = np.asarray(scenario.fluid.gravity, dtype=float)
    derivatives = _spread_impulses(track.time, track.states, track.derivatives, track.contacts, spec.contact_duration)
    rate = 1.0 / float(np.median(np.diff(track.time)))
    # the tailrace continues a device that left through an outlet; one that left the domain
    # elsewhere (a free surface, a truncated boundary) has no flow to be carried on by that the
    # scenario knows, so its recording ends where the tracking did
    tailrace = spec.tailrace_duration if track.status == "exited" else 0.0
    time, states, derivatives, pressure = _extend(
        track.time, track.states, derivatives, track.pressure, spec.pipe_duration, tailrace, rate,
        gravity, scenario.fluid.density, spec.handling_turns, scenario.body, scenario.fluid)
    kinematics = kinematics_from_states(time - time[0], states, derivatives,
                                        pressure=pressure - exposure.atmospheric_pressure)
    profile = load_profile() if profile is None else profile
    specific_force = specific_force_at(kinematics, profile.accelerometer.position_body, gravity=tuple(gravity))
    recording = simulate_recording(kinematics, profile, seed=seed,
                                   gravity=tuple(gravity), surface_z=exposure.surface_z,
                                   fluid_density=scenario.fluid.density,
                                   atmospheric_pressure=exposure.atmospheric_pressure)
    metadata = dict(recording.metadata)
    metadata.update({"synthetic": "true", "scenario": str(scenario.source), "seed": str(seed),
                     "status": track.status, "outlet": track.outlet, "label": spec.label,
                     "time_origin": "recording time 0 = truth time_s 0"})
    if spec.flow_error_rms > 0:
        metadata["truth_flow_error"] = (f"{spec.flow_error_rms:g} m/s rms at {spec.flow_error_wavelength:g} m, seed "
                                        f"{seed if spec.flow_error_seed is None else spec.flow_error_seed} (the device "
                                        "met the field file's flow plus this divergence-free perturbation)")
    recording = Recording(**{**recording.__dict__, "metadata": metadata})
    truth = _truth_table(time - time[0], states, derivatives, pressure, specific_force)
    reading = _band_limited_reading(kinematics, profile, seed, gravity, exposure, scenario.fluid.density)
    events = _truth_events(track.events, time[0], truth, reading, profile)
    return Deployment(recording=recording, truth=truth, truth_events=events, status=track.status)


def _truth_table(time, states, derivatives, pressure, specific_force):
    from ..physics.rotation import euler_from_quaternion

    euler = np.degrees(euler_from_quaternion(states[:, 3:7]))
    table = {"time_s": time}
    for i, name in enumerate(("x", "y", "z", "e1", "e2", "e3", "e4", "u", "v", "w", "p", "q", "r")):
        table[name] = states[:, i]
    for i, name in enumerate(("roll_deg", "pitch_deg", "yaw_deg")):
        table[name] = euler[:, i]
    for i, name in enumerate(("u_dot", "v_dot", "w_dot", "p_dot", "q_dot", "r_dot")):
        table[name] = derivatives[:, 7 + i]
    for i, name in enumerate(("accel_x_g", "accel_y_g", "accel_z_g")):
        table[name] = specific_force[:, i] / STANDARD_GRAVITY  # true specific force at the accelerometer
    table["pressure_pa"] = pressure
    table["event"] = ""
    return pd.DataFrame(table)


@dataclass(frozen=True)
class _Reading:
    """The noise-free, band-limited accelerometer reading (device rate, recording clock)."""

    time_s: np.ndarray
    magnitude_g: np.ndarray  # clipped at the range, as the device would read it
    unclipped_magnitude_g: np.ndarray  # the same without the range limit
    clipped: np.ndarray  # any axis at its rail

    def highpassed_g(self) -> np.ndarray:
        width = 2 * int(round(0.5 * HIGHPASS_WINDOW_S / float(np.median(np.diff(self.time_s))))) + 1
        kernel = np.ones(width) / width
        padded = np.pad(self.magnitude_g, width // 2, mode="edge")
        return self.magnitude_g - np.convolve(padded, kernel, mode="valid")


def _band_limited_reading(kinematics, profile, seed, gravity, exposure, density) -> _Reading:
    """The accelerometer through the profile's own pipeline with every error source removed
    but the anti-alias filter and the range (module docstring)."""
    from dataclasses import replace

    from .recording import FLAG_ACCEL_SATURATED

    accel = profile.accelerometer
    ideal = replace(accel.without_errors(), bandwidth_hz=accel.bandwidth_hz)
    readings = []
    for spec in (ideal, replace(ideal, range_min=-1e12, range_max=1e12)):
        recording = simulate_recording(kinematics, replace(profile, accelerometer=spec), seed=seed,
                                       gravity=tuple(gravity), surface_z=exposure.surface_z, fluid_density=density,
                                       atmospheric_pressure=exposure.atmospheric_pressure)
        readings.append(recording)
    clipped, unclipped = readings
    return _Reading(time_s=clipped.time_s,
                    magnitude_g=np.linalg.norm(clipped.accel, axis=1) / STANDARD_GRAVITY,
                    unclipped_magnitude_g=np.linalg.norm(unclipped.accel, axis=1) / STANDARD_GRAVITY,
                    clipped=(clipped.flags & FLAG_ACCEL_SATURATED) != 0)


def _strike_resolution(rows, reading: _Reading) -> None:
    """Set ``resolvable``/``resolution``/``in_band_peak_accel_g`` of the strike rows (module docstring)."""
    from scipy.signal import find_peaks, peak_prominences, peak_widths

    t, magnitude = reading.time_s, reading.magnitude_g
    fs = 1.0 / float(np.median(np.diff(t)))
    peaks, _ = find_peaks(magnitude)
    window = int(round(STRIKE_BACKGROUND_WINDOW_S * fs))
    strikes = [row for row in rows if row["kind"] == "strike"]
    located = []
    for row in strikes:
        lo, hi = np.searchsorted(t, [row["t_peak"] - PEAK_SEARCH_BEFORE_S, row["t_peak"] + PEAK_SEARCH_AFTER_S])
        inside = peaks[(peaks >= lo) & (peaks < hi)]
        if inside.size == 0 or magnitude[inside].max() < STRIKE_THRESHOLD_G:
            row.update(resolvable=False, resolution="below_threshold")
            if inside.size:
                row["in_band_peak_accel_g"] = float(reading.unclipped_magnitude_g[inside].max())
            continue
        peak = int(inside[np.argmax(magnitude[inside])])
        row["in_band_peak_accel_g"] = float(reading.unclipped_magnitude_g[max(lo, 0):hi].max())
        prominence, left, right = peak_prominences(magnitude, [peak], wlen=2 * window + 1)
        width = peak_widths(magnitude, [peak], rel_height=0.5, prominence_data=(prominence, left, right))[0][0]
        guard = max(int(np.ceil(2 * width)), int(round(0.003 * fs)))
        rough = reading.highpassed_g()
        flanks = [rough[max(peak - guard - window, 0):max(peak - guard, 0)], rough[peak + guard + 1:peak + guard + 1 + window]]
        background = max((float(np.sqrt(np.mean(f * f))) if f.size else 0.0) for f in flanks)
        if prominence[0] < max(STRIKE_ISOLATION_RATIO * background, STRIKE_MIN_PROMINENCE_G):
            row.update(resolvable=False, resolution="buried")
            continue
        located.append((row, peak))
    # one strike per resolved pulse: the largest in-band peak keeps it
    run_id = np.cumsum(~reading.clipped)  # samples of one contiguous clipped run share an id
    located.sort(key=lambda item: -item[0]["in_band_peak_accel_g"])
    kept = []
    for row, peak in located:
        merged = any(abs(t[peak] - t[other]) < STRIKE_MIN_SEPARATION_S
                     or (reading.clipped[peak] and reading.clipped[other] and run_id[peak] == run_id[other])
                     for other in kept)
        if merged:
            row.update(resolvable=False, resolution="merged")
        else:
            row.update(resolvable=True, resolution="")
            kept.append(peak)


def _scrape_resolution(row, reading: _Reading) -> None:
    lo, hi = np.searchsorted(reading.time_s, [row["t_start"], row["t_end"]], side="left")
    rough = reading.highpassed_g()[lo:max(hi, lo + 1)]
    roughness = float(np.sqrt(np.mean(rough * rough))) if rough.size else 0.0
    if roughness < SCRAPE_ROUGHNESS_THRESHOLD_G:
        row.update(resolvable=False, resolution="too_smooth")
    elif row["t_end"] - row["t_start"] < SCRAPE_MIN_DURATION_S:
        row.update(resolvable=False, resolution="too_short")
    else:
        row.update(resolvable=True, resolution="")


def _nadir_resolution(row, truth, profile) -> None:
    """Widen the nadir to where the true pressure is within the resolution of its minimum."""
    resolution = NADIR_RESOLUTION_LSB * profile.pressure.lsb
    time = truth["time_s"].to_numpy()
    pressure = truth["pressure_pa"].to_numpy()
    index = int(np.argmin(np.abs(time - row["t_start"])))
    near = pressure <= pressure[index] + resolution
    lo = index
    while lo > 0 and near[lo - 1]:
        lo -= 1
    hi = index
    while hi < len(near) - 1 and near[hi + 1]:
        hi += 1
    row["t_start"], row["t_end"], row["t_peak"] = float(time[lo]), float(time[hi]), float(time[index])
    drop = float(pressure[0] - pressure[index])  # the record starts at the acclimation pressure
    ok = drop >= resolution
    row.update(resolvable=ok, resolution="" if ok else "below_resolution")


def _truth_events(events, time_origin, truth, reading: _Reading | None = None, profile=None):
    """The tracker's contacts and shear spans, in recording time, as a truth-events table,
    with each event's resolvability when the band-limited ``reading`` is given."""
    rows = []
    for _, event in events.iterrows():
        kind = TRUTH_EVENT_KINDS.get(event["kind"])
        if kind is None:  # "touch": contact too gentle to be a strike or a scrape
            continue
        start = float(event["t_start_s"]) - time_origin
        end = float(event["t_end_s"]) - time_origin
        # the contact pulse is spread over +-contact_duration/2 around the impulse: look a little wider
        window = ((truth["time_s"] >= start - 2e-3) & (truth["time_s"] <= end + 2e-3)).to_numpy()
        peak_time, peak_g = np.nan, np.nan
        if window.any() and kind in ("strike", "scrape"):
            magnitude = np.linalg.norm(truth.loc[window, ["accel_x_g", "accel_y_g", "accel_z_g"]].to_numpy(), axis=1)
            peak = int(np.argmax(magnitude))
            peak_time, peak_g = float(truth["time_s"].to_numpy()[window][peak]), float(magnitude[peak])
        rows.append({"kind": kind, "t_start": start, "t_end": end, "t_peak": peak_time,
                     "peak_accel_g": peak_g, "x_m": event["x_m"], "y_m": event["y_m"], "z_m": event["z_m"],
                     "solid": event["solid"], "magnitude": event["magnitude"], "units": event["units"],
                     "resolvable": True, "resolution": "", "in_band_peak_accel_g": np.nan})
        truth.loc[(truth["time_s"] >= start) & (truth["time_s"] <= end), "event"] = kind
    if reading is not None:
        _strike_resolution(rows, reading)
        for row in rows:
            if row["kind"] == "scrape":
                _scrape_resolution(row, reading)
            elif row["kind"] == "pressure_nadir":
                _nadir_resolution(row, truth, profile)
    columns = ["kind", "t_start", "t_end", "t_peak", "peak_accel_g", "x_m", "y_m", "z_m", "solid", "magnitude", "units",
               "resolvable", "resolution", "in_band_peak_accel_g"]
    return pd.DataFrame(rows, columns=columns)


def write_deployment(deployment: Deployment, out_dir) -> dict:
    """``recording.csv``, ``recording.h5``, ``truth.csv`` and ``truth_events.csv`` in ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"recording_csv": out_dir / "recording.csv", "recording_h5": out_dir / "recording.h5",
             "truth": out_dir / "truth.csv", "truth_events": out_dir / "truth_events.csv"}
    write_recording_csv(deployment.recording, paths["recording_csv"])
    write_recording_hdf5(deployment.recording, paths["recording_h5"])
    for key in ("truth", "truth_events"):
        table = deployment.truth if key == "truth" else deployment.truth_events
        with atomic_path(paths[key]) as tmp:
            with open(tmp, "w") as handle:
                handle.write("# synthetic: true (sensorfish record; not a field measurement)\n")
                table.to_csv(handle, index=False, float_format="%.10g")
    return paths
