"""Reading uwv bags without ROS: time histories aligned on the control steps.

A bag is a rosbag2 folder (``metadata.yaml`` + one ``.mcap``) or a bare ``.mcap`` file. The
MCAP records are walked by our own reader (:mod:`uwv_analysis.mcapio`: about 3x faster than
rosbags' Reader and 7x faster than the ``mcap`` library's stream reader on a 60 s bag, and it
keeps every message before the cut of a file whose recorder was killed); for an intact file
the ``mcap`` library reads the file's own summary, and a disagreement with what was read is
reported. The CDR bytes are parsed with :mod:`uwv_wire.cdr` (no ROS, no generic
deserialisation), and each topic becomes an array with one row per step, aligned on the
stamps of ``/uwv/ground_truth/odom``; rows with no message are NaN.

A bag of a run without the simulator (``scripts/run_vehicle.sh`` on a vehicle's drivers) has
no ground truth and no end-of-run record. Its steps are then the stamps of ``/uwv/odom`` (the
estimated state, the control steps), and its time is counted from the first
``/uwv/reference``: the trajectory's t = 0 (the vehicle's clock does not start at 0). The
paper's metrics come from the estimated state in either case; the true-state and estimation
error figures need the ground truth and are NaN.

:func:`read_bag` never raises for a partial bag: :attr:`BagRun.problems` says what was
missing or damaged (including an incomplete bag: per-step topics short of the run's steps,
from the simulator's end-of-run record), and :meth:`BagRun.metrics` computes what the data
allow. The IMU's readings (``/uwv/sensors/imu``, at their own rate) are not aligned; they give
:attr:`BagRun.gyro_bias`, the gyro's bias about the heading over the run
(``uwv_estimation.imu_check.GyroBias``), and :attr:`BagRun.gyro_problem` when it is too large.
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from uwv_dynamics.errors import UWVError
from uwv_dynamics.paramfile import safe_load
from uwv_wire import cdr

from .metrics import T1, T2, estimation_metrics, integral_abs, rmse, wrap_error

__all__ = ['BagError', 'BagRun', 'read_bag', 'TOPICS']

UNSTAMPED = {'/uwv/observer/gains'}  # no header: aligned by order
STATUS = '/uwv/sim/status'
# Topics the simulator publishes once per step (whatever the mode); in lockstep every other
# per-step topic has one message per step too.
SIM_STEP_TOPICS = ('/clock', '/uwv/odom', '/uwv/ground_truth/odom', '/uwv/thrusters/state',
                   '/uwv/ground_truth/disturbance')
# What only a simulator publishes (the true state and disturbance, the thrust produced): not
# missing from the bag of a run on a vehicle's drivers.
SIM_ONLY_TOPICS = ('/uwv/ground_truth/odom', '/uwv/ground_truth/disturbance', '/uwv/thrusters/state')
VEHICLE_RUN = 'a run without uwv-sim'
IMU = '/uwv/sensors/imu'
PARAMETER_EVENTS = '/parameter_events'  # the parameters changed while the run went (uwv_ros.live)


class BagError(UWVError, RuntimeError):
    """Not a bag at all, or nothing in it that the analysis can use."""


# One-message extractors (the fallback for messages off a topic's common layout): each
# returns (stamp ns or None, tuple of floats), quaternions as 4 numbers. The common layout of
# a topic is decoded in bulk by _bulk (vectorised), which keeps a 60 s bag (60,000 messages)
# well under a second; read_bag then checks finiteness and turns quaternions into angles.


def _odom(raw: bytes, topic: str):
    ns, eta, nu = cdr.odometry(raw, topic)
    return ns, (*eta[:3], *cdr.euler_to_quaternion(*eta[3:]), *nu)


def _ref(raw: bytes, topic: str):
    ns, p, v, a = cdr.reference(raw, topic)
    return ns, (*p[:3], *cdr.euler_to_quaternion(*p[3:]), *v, *a)


def _wrench(raw: bytes, topic: str):
    ns, w = cdr.wrench_stamped(raw, topic)
    return ns, tuple(w)


def _efforts(raw: bytes, topic: str):
    ns, e = cdr.joint_efforts_any(raw, topic)
    return ns, tuple(e)


def _gains(raw: bytes, topic: str):
    return None, tuple(cdr.float64_multiarray(raw, topic))  # unstamped: the log time is used


# topic -> (series name, extractor, index of a quaternion [x y z w] in the row or None)
TOPICS: dict[str, tuple[str, Callable, int | None]] = {
    '/uwv/ground_truth/odom': ('x_true', _odom, 3),
    '/uwv/odom': ('y_meas', _odom, 3),
    '/uwv/reference': ('ref', _ref, 3),
    '/uwv/controller/tau_eta': ('tau_eta', _wrench, None),
    '/uwv/wrench_cmd': ('tau', _wrench, None),
    '/uwv/wrench_allocated': ('tau_alloc', _wrench, None),
    '/uwv/disturbance_estimate': ('d_hat_force', _wrench, None),
    '/uwv/ground_truth/disturbance': ('d_true_force', _wrench, None),
    '/uwv/thrusters/cmd': ('f_cmd', _efforts, None),
    '/uwv/thrusters/state': ('f_thrust', _efforts, None),
    '/uwv/observer/gains': ('gains', _gains, None),
}


def _blocks(topic: str, raw: bytes) -> list[tuple[int, int]] | None:
    """(offset, count) of the double blocks of a little-endian message (see uwv_wire.cdr)."""
    if raw[1] != 1:
        return None
    probe = cdr.imu_blocks if topic == IMU else {
        _odom: cdr.odometry_blocks, _wrench: cdr.wrench_blocks, _ref: cdr.reference_blocks,
        _efforts: cdr.effort_blocks, _gains: cdr.float64_multiarray_blocks}.get(TOPICS[topic][1])
    try:
        return probe(raw) if probe else None
    except (cdr.MessageError, struct.error):
        return None


def _bulk(topic: str, datas: list[bytes], log_times: list[int]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Decode the messages of the topic's common layout at once.

    Returns (stamps, rows, indices of the messages left for one-by-one decoding). The stamp is
    the header's, or for an unstamped topic the log time."""
    first = datas[0]
    blocks = _blocks(topic, first)
    if not blocks:
        return np.empty(0, np.int64), np.empty((0, 0)), list(range(len(datas)))
    length = len(first)
    # everything before the first value (frame strings, counts, layout) must match the first
    # message; a header's stamp (bytes 4-12) may differ
    unstamped = topic in UNSTAMPED
    begin, const_end = (4 if unstamped else 12), blocks[0][0]
    same = [k for k, d in enumerate(datas) if len(d) == length and d[begin:const_end] == first[begin:const_end]]
    rest = sorted(set(range(len(datas))) - set(same))
    buf = np.frombuffer(b''.join(datas[k] for k in same), dtype=np.uint8).reshape(len(same), length)
    if unstamped:
        stamps = np.asarray(log_times, dtype=np.int64)[same]
    else:
        stamps = (buf[:, 4:8].copy().view('<i4')[:, 0].astype(np.int64) * 1_000_000_000
                  + buf[:, 8:12].copy().view('<u4')[:, 0].astype(np.int64))
    cols = [np.ascontiguousarray(buf[:, off:off + 8 * n]).view('<f8') for off, n in blocks]
    return stamps, np.concatenate(cols, axis=1), rest


def _euler_columns(arr: np.ndarray, q: int) -> tuple[np.ndarray, np.ndarray]:
    """Replace the quaternion columns q..q+3 by zyx Euler angles; rows with a non-unit
    quaternion are flagged bad."""
    x, y, z, w = (arr[:, q + k] for k in range(4))
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    bad = np.abs(norm - 1.0) > 1e-6
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    out = np.concatenate([arr[:, :q], np.stack([phi, theta, psi], axis=1), arr[:, q + 4:]], axis=1)
    return out, bad


@dataclass
class BagRun:
    """A recorded run aligned on the ground-truth stamps (a simulator's bag) or on the
    estimated state's (a vehicle's). Missing topics are absent."""

    path: Path
    t: np.ndarray
    series: dict[str, np.ndarray]
    counts: dict[str, int]
    info: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    rejected: int = 0
    summary: dict | None = None  # the simulator's end-of-run record (/uwv/sim/status 'done')
    incomplete: dict[str, tuple[int, int]] = field(default_factory=dict)  # topic -> (in bag, expected)
    origin_ns: int = 0  # the stamp of t = 0: the simulator's clock zero, or a vehicle run's first reference
    gyro_bias: tuple[float, float, float] | None = None  # (bias, its standard error) [rad/s], readings [s]
    gyro_problem: str | None = None  # why that bias is too large (GyroBias.problem)
    # the parameters changed while the run went, in stamp order: t_s, node, name, value
    parameter_changes: list[dict] = field(default_factory=list)

    @property
    def has_truth(self) -> bool:
        """A simulator's bag: the true state is recorded."""
        return 'x_true' in self.series

    @property
    def state_source(self) -> str:
        """Which state the holds, settling times and figures use: ``true`` where the bag has
        it, else ``estimated`` (a run on a vehicle, where the estimate is all there is)."""
        return 'true' if self.has_truth else 'estimated'

    @property
    def has_tracking(self) -> bool:
        """The reference and a state to hold it against (the true one, or a vehicle's estimate)."""
        return self.has('ref') and (self.has_truth or self.has('y_meas'))

    @property
    def eta_state(self) -> np.ndarray:
        """The true pose where recorded, else the estimated one (see :attr:`state_source`)."""
        return self.eta_true if self.has_truth else self.eta_meas

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def scenario(self) -> str:
        return self.info.get('scenario', '?')

    @property
    def controller(self) -> str:
        return self.info.get('controller', '?')

    def has(self, *names: str) -> bool:
        return all(n in self.series for n in names)

    @property
    def eta_true(self) -> np.ndarray:
        return self.series['x_true'][:, :6]

    @property
    def eta_meas(self) -> np.ndarray:
        """The state the vehicle knows: /uwv/odom (the estimator's output)."""
        return self.series['y_meas'][:, :6]

    @property
    def eta_d(self) -> np.ndarray:
        return self.series['ref'][:, :6]

    @property
    def tau_eta(self) -> np.ndarray:
        return self.series['tau_eta']

    @property
    def period(self) -> float:
        """[s] the step: the median spacing of the steps (0.01 for a run of one step)."""
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else 0.01

    @property
    def end_s(self) -> float:
        """[s] where the run's last step ends (0 for a run of none)."""
        return float(self.t[-1]) + self.period if self.t.size else 0.0

    def metrics(self, t1: float = T1, t2: float = T2) -> dict[str, float]:
        """RMSE_z [m], RMSE_psi [deg] over the steps that have both the state and the reference,
        from the estimated state (/uwv/odom, what the vehicle knows, as the paper measured);
        rmse_z_true_m, rmse_psi_true_deg from the true state; INT_z [N s], INT_psi [N m s] over
        [t1, t2]. A metric whose topics are missing is NaN."""
        out = {'rmse_z_m': math.nan, 'rmse_psi_deg': math.nan, 'int_z': math.nan, 'int_psi': math.nan,
               'rmse_z_true_m': math.nan, 'rmse_psi_true_deg': math.nan}
        for series, suffix in (('y_meas', ''), ('x_true', '_true')):
            if self.has(series, 'ref'):
                eta = self.series[series][:, :6]
                ok = ~np.isnan(self.eta_d[:, 0]) & ~np.isnan(eta[:, 0])
                e_z = eta[ok, 2] - self.eta_d[ok, 2]
                e_psi = wrap_error(eta[ok, 5] - self.eta_d[ok, 5])
                out[f'rmse_z{suffix}_m'] = rmse(e_z)
                out[f'rmse_psi{suffix}_deg'] = math.degrees(rmse(e_psi))
        if self.has('tau_eta'):
            ok = ~np.isnan(self.tau_eta[:, 0])
            out['int_z'] = integral_abs(self.t[ok], self.tau_eta[ok, 2], t1, t2, self.period)
            out['int_psi'] = integral_abs(self.t[ok], self.tau_eta[ok, 5], t1, t2, self.period)
        if self.has('d_hat_force', 'd_true_force'):
            out.update(estimation_metrics(self.t, self.series['d_hat_force'], self.series['d_true_force'], t1))
        else:
            out.update(est_rmse_z_n=math.nan, est_rmse_psi_nm=math.nan)
        return out


def _info_from(path: Path, folder: Path | None) -> dict[str, str]:
    info: dict[str, str] = {}
    meta = folder / 'metadata.yaml' if folder else None
    if meta and meta.exists():
        try:
            doc = safe_load(meta.read_text()) or {}
            custom = (doc.get('rosbag2_bagfile_information') or {}).get('custom_data') or {}
            for k in ('scenario', 'controller', 'seed', 'observer'):
                if f'uwv.{k}' in custom:
                    info[k] = str(custom[f'uwv.{k}'])
        except yaml.YAMLError:
            pass
    if 'scenario' not in info:  # bags/<scenario>_<controller>[_<time>]
        m = re.match(r'(nominal|parametric|load_drop)_(bs|abs|nlpd|anlpd)(?:_|$)', (folder or path).name)
        if m:
            info.update(scenario=m.group(1), controller=m.group(2))
    return info


def _mcap_file(path: Path) -> tuple[Path, Path | None, list[str]]:
    problems: list[str] = []
    if path.is_file():
        if path.suffix != '.mcap':
            raise BagError(f'{path}: not a bag (expected a rosbag2 folder or an .mcap file)')
        return path, None, problems
    if not path.is_dir():
        raise BagError(f'{path}: no such bag')
    files = sorted(path.glob('*.mcap'))
    if not files:
        raise BagError(f'{path}: not a bag (no .mcap file in the folder)')
    if not (path / 'metadata.yaml').exists():
        holder = _run_going(path)
        if holder is not None:
            problems.append(f'no metadata.yaml yet: the run is still going ({holder} holds {path}.logs/run.lock); '
                            'read the MCAP stream as far as it is written')
        else:
            problems.append('no metadata.yaml: the recorder did not close the bag (killed?); '
                            'read the MCAP stream as far as it goes')
    return files[0], path, problems


def _run_going(folder: Path) -> str | None:
    """Who is still recording into ``folder`` ('supervisor pid N'), or None: the supervisor of a
    run holds an exclusive lock on ``<bag>.logs/run.lock`` for its life (uwv_bringup.launch.claim_bag)."""
    import fcntl

    try:
        fh = open(Path(f'{folder}.logs') / 'run.lock')
    except OSError:
        return None
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            pid = fh.read().strip()
            return f'supervisor pid {pid}' if pid.isdigit() else 'its supervisor'
        fcntl.flock(fh, fcntl.LOCK_UN)
    return None


def read_bag(path: str | Path) -> BagRun:
    """Read a uwv bag folder or .mcap file; see the module docstring."""
    from .mcapio import iter_messages

    path = Path(path)
    file, folder, problems = _mcap_file(path)
    raw: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    counts: dict[str, int] = {}
    rejected = 0
    try:
        messages, complete = iter_messages(file)
    except (ValueError, OSError) as exc:
        raise BagError(f'{path}: not a readable MCAP file ({exc})') from None
    datas: dict[str, tuple[list[bytes], list[int]]] = {}
    imu: list[bytes] = []
    events: list[bytes] = []
    summary = None
    for topic, log_time, data in messages:
        counts[topic] = counts.get(topic, 0) + 1
        if topic == STATUS:
            summary = _done_summary(data) or summary
        if topic in TOPICS:
            d, lt = datas.setdefault(topic, ([], []))
            d.append(data)
            lt.append(log_time)
        elif topic == IMU:
            imu.append(data)
        elif topic == PARAMETER_EVENTS:
            events.append(data)
    for topic, (msgs, log_times) in datas.items():
        stamps, rows, rest = _bulk(topic, msgs, log_times)
        extra_st, extra_rows = [], []
        for k in rest:
            try:
                ns, row = TOPICS[topic][1](msgs[k], topic)
            except (cdr.MessageError, struct.error, IndexError):
                rejected += 1
                continue
            extra_st.append(log_times[k] if ns is None else ns)
            extra_rows.append(row)
        if extra_rows:
            width = rows.shape[1] if rows.size else max(len(r) for r in extra_rows)
            ok = [k for k, r in enumerate(extra_rows) if len(r) == width]
            rejected += len(extra_rows) - len(ok)
            add = np.asarray([extra_rows[k] for k in ok], dtype=float).reshape(len(ok), width)
            stamps = np.concatenate([stamps, np.asarray([extra_st[k] for k in ok], dtype=np.int64)])
            rows = add if rows.size == 0 else np.concatenate([rows, add])
        if rows.size == 0:
            continue
        raw[topic] = (stamps, rows)
    # vectorised checks: finite values, unit quaternions
    for topic in list(raw):
        stamps, arr = raw[topic]
        bad = ~np.all(np.isfinite(arr), axis=1)
        q = TOPICS[topic][2]
        if q is not None:
            arr, bad_q = _euler_columns(arr, q)
            bad |= bad_q
        rejected += int(bad.sum())
        if np.all(bad):
            del raw[topic]
            continue
        raw[topic] = (stamps[~bad], arr[~bad])
    if not complete:
        problems.append('the MCAP file ends inside a record (its writer was killed): kept every complete '
                        'message before that point')
    else:
        from .mcapio import summary_counts

        indexed = summary_counts(file)  # the file's own statistics, through the mcap library
        # (a channel with no message, such as the ground truth of a vehicle's run, is in the
        # summary with 0 and not in what was read: that agrees)
        diff = [] if indexed is None else sorted(
            t for t in set(indexed) | set(counts) if indexed.get(t, 0) != counts.get(t, 0))
        if diff:
            problems.append('the MCAP summary disagrees with the messages read: ' + ', '.join(
                f'{t} {counts.get(t, 0)} read, {indexed.get(t, 0)} in the summary' for t in diff))
    if not counts and complete:
        raise BagError(f'{path}: empty bag (no messages)')
    if rejected:
        problems.append(f'{rejected} message(s) rejected (non-finite or malformed)')
    incomplete = expected_shortfall(counts, summary)
    # a run without the simulator: nothing of the simulator's in the bag at all
    vehicle = summary is None and not any(counts.get(t) for t in (*SIM_ONLY_TOPICS, STATUS))
    if vehicle:
        problems.append(VEHICLE_RUN + ' (no ground truth, no end-of-run record): the steps are '
                        'those of /uwv/odom and t = 0 is the first /uwv/reference; the true-state '
                        'and estimation-error figures need a simulator; message counts not checked '
                        '(run_vehicle.sh checks them when it stops)')
    elif summary is None:
        problems.append(f'no end-of-run record ({STATUS} "done"): the run did not finish, '
                        'or this bag is not from uwv-sim; '
                        'message counts not checked')
    elif incomplete:
        problems.append('incomplete bag: ' + ', '.join(f'{t} {n} of {m}' for t, (n, m) in incomplete.items()))
    missing = [t for t in TOPICS if t not in raw and not (vehicle and t in SIM_ONLY_TOPICS)]
    if missing:
        problems.append('missing topics: ' + ', '.join(missing))
    origin = 0
    if '/uwv/ground_truth/odom' in raw:
        grid = np.asarray(raw['/uwv/ground_truth/odom'][0], dtype=np.int64)
    elif vehicle and '/uwv/odom' in raw:
        grid = np.asarray(raw['/uwv/odom'][0], dtype=np.int64)
        origin = int(raw['/uwv/reference'][0].min()) if '/uwv/reference' in raw else int(grid.min())
    else:
        raise BagError(f'{path}: no /uwv/ground_truth/odom (a simulator\'s run) or /uwv/odom (a vehicle\'s) '
                       'messages, so no time base; ' + ('; '.join(problems) if problems else 'nothing to analyse'))
    grid = np.unique(grid)
    series: dict[str, np.ndarray] = {}
    for topic, (st_arr, arr) in raw.items():
        out = np.full((grid.size, arr.shape[1]), np.nan)
        if topic in UNSTAMPED:
            # no stamp in the message: the observer publishes exactly one per step, in order,
            # so the k-th message (by log time) belongs to step k
            rows = arr[np.argsort(st_arr, kind='stable')][: grid.size]
            out[: rows.shape[0]] = rows
            series[TOPICS[topic][0]] = out
            continue
        idx = np.minimum(np.searchsorted(grid, st_arr), grid.size - 1)
        ok = grid[idx] == st_arr
        out[idx[ok]] = arr[ok]
        series[TOPICS[topic][0]] = out
    gyro = _gyro_bias(imu)
    changes = parameter_changes(events, origin, problems)
    return BagRun(path=path, t=(grid - origin) * 1e-9, series=series, counts=counts, info=_info_from(path, folder),
                  problems=problems, rejected=rejected, summary=summary, incomplete=incomplete,
                  origin_ns=origin, gyro_bias=gyro.estimate(), gyro_problem=gyro.problem(),
                  parameter_changes=changes)


# rcl_interfaces/ParameterValue.type -> the field that holds the value
_VALUE_FIELD = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
                5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
                8: 'double_array_value', 9: 'string_array_value'}


def parameter_changes(msgs: list[bytes], origin_ns: int, problems: list[str]) -> list[dict]:
    """Every parameter changed in ``/parameter_events`` messages (as the recorder keeps them:
    sets while the run went), in stamp order: ``t_s`` (from ``origin_ns``), ``node``, ``name``,
    ``value`` (a list for an array). Decoded by rosbags' deserialiser, whose Jazzy typestore is
    built only for a bag that has such a message (0.25 s)."""
    if not msgs:
        return []
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    out = []
    bad = 0
    for raw in msgs:
        try:
            ev = store.deserialize_cdr(raw, 'rcl_interfaces/msg/ParameterEvent')
        except Exception:  # noqa: BLE001 - rosbags raises several kinds for a malformed message
            bad += 1
            continue
        ns = ev.stamp.sec * 1_000_000_000 + ev.stamp.nanosec
        for p in (*ev.changed_parameters, *ev.deleted_parameters):
            field_name = _VALUE_FIELD.get(int(p.value.type))
            value = None if field_name is None else getattr(p.value, field_name)
            if hasattr(value, 'tolist'):
                value = value.tolist()
            out.append({'t_s': (ns - origin_ns) * 1e-9, 'node': ev.node, 'name': p.name,
                        'value': list(value) if isinstance(value, (list, tuple)) else value})
    if bad:
        problems.append(f'{PARAMETER_EVENTS}: {bad} message(s) not readable')
    out.sort(key=lambda c: c['t_s'])
    return out


def _gyro_bias(msgs: list[bytes]):
    """``GyroBias`` over the IMU readings, in stamp order, decoded as the aligned topics are
    (malformed, non-finite or non-unit ones left out: the bag's own checks are of those topics)."""
    from uwv_estimation.imu_check import GyroBias

    gyro = GyroBias()
    if not msgs:
        return gyro
    stamps, rows, rest = _bulk(IMU, msgs, [])
    extra = []
    for k in rest:
        try:
            ns, q, w = cdr.imu(msgs[k], IMU)
        except (cdr.MessageError, struct.error, IndexError):
            continue
        extra.append((ns, (*q, *w)))
    if extra:
        stamps = np.concatenate([stamps, np.asarray([ns for ns, _ in extra], dtype=np.int64)])
        add = np.asarray([row for _, row in extra], dtype=float)
        rows = add if rows.size == 0 else np.concatenate([rows, add])
    if rows.size == 0:
        return gyro
    att, bad = _euler_columns(rows, 0)  # phi, theta, psi, p, q, r
    bad |= ~np.all(np.isfinite(rows), axis=1)
    order = np.argsort(stamps[~bad], kind='stable')
    for ns, row in zip(stamps[~bad][order].tolist(), att[~bad][order].tolist()):
        gyro.add(ns, *row)
    return gyro


def _done_summary(raw: bytes) -> dict | None:
    """The JSON of a std_msgs/String 'done {...}' (CDR: header, uint32 length, chars, NUL)."""
    import json

    try:
        n = struct.unpack_from('<I' if raw[1] == 1 else '>I', raw, 4)[0]
        text = bytes(raw[8:8 + n]).rstrip(b'\0').decode()
    except (struct.error, IndexError, UnicodeDecodeError):
        return None
    if not text.startswith('done '):
        return None
    try:
        return json.loads(text[5:])
    except ValueError:
        return None


def expected_shortfall(counts: dict[str, int], summary: dict | None) -> dict[str, tuple[int, int]]:
    """Per-step topics with fewer (or more) messages than the run's steps: topic -> (in bag,
    expected). The expectation is the bag's own record of the run (the simulator's summary)."""
    if summary is None or 'steps' not in summary:
        return {}
    steps = int(summary['steps'])
    topics = list(SIM_STEP_TOPICS)
    if summary.get('mode', 'lockstep') == 'lockstep':
        topics += [t for t in TOPICS if t not in topics]
    expected = {t: steps for t in topics}
    # the sensors publish at their own rates: the simulator's summary says how many readings
    expected.update({t: int(n) for t, n in summary.get('sensor_counts', {}).items()})
    return {t: (counts.get(t, 0), n) for t, n in expected.items() if counts.get(t, 0) != n}


def main(argv: list[str] | None = None) -> int:
    """``python -m uwv_analysis.bagio BAG``: print a bag's metrics (the run script's summary)."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print('usage: python -m uwv_analysis.bagio BAG', file=sys.stderr)
        return 2
    try:
        run = read_bag(args[0])
    except UWVError as exc:
        print(f'uwv: {exc}', file=sys.stderr)
        return 1
    from .metrics import summary_lines

    m = run.metrics()
    print('\n'.join(summary_lines(m, run.end_s)))
    print(f'  bag      {run.path}  ({sum(run.counts.values())} messages, {run.t.size} steps)')
    if not run.has_truth:
        print('  state    estimated (/uwv/odom; no ground truth in the bag); t = 0 at the first /uwv/reference')
    if run.parameter_changes:  # gains set while it ran (scripts/param.sh): each judged on what followed it
        from .analyze import parameter_lines, parameter_segments

        for line in parameter_lines(parameter_segments(run)):
            print(f'  {line}')
    for p in run.problems:
        if not p.startswith(VEHICLE_RUN):  # said by the line above
            print(f'  note: {p}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
