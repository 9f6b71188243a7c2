"""Ray-traced backend: Sionna RT paths through the scene's environment.

Contract: :class:`~fmcw_sim._src.backend.Backend`, like the analytic backend:
``paths(scene, t0, dt)`` returns a :class:`~fmcw_sim._src.backend.PathSet` (amplitude,
delay, Doppler per virtual channel and instant, and the targets that a path
reaches), which goes through the same fidelity levels, IF synthesis and processing.

How the paths are made
----------------------
* **Targets.** Every scatterer of every target (point, pedestrian segment, cyclist
  spoke...) is a scattering point of one Sionna RT ``SensingTarget``. ``RCSSolver``
  traces from each point to the radar: both legs may be direct, reflected or
  refracted (``max_depth``), and a leg that an environment object blocks is absent
  (shadowing). Sionna's coefficient for a unit-RCS point is, in free space,
  ``lambda / ((4 pi)^1.5 R^2)``; multiplied by ``sqrt(P_t) G sqrt(sigma(t))`` it is
  the radar-equation amplitude of the analytic backend. ``sigma(t)`` (ellipsoid
  aspect etc.) comes from the target model at each chirp, so the RCS is the same as
  the analytic backend's.
* **Motion.** Paths are traced again every ``retrace_every_chirps`` chirps, at the
  middle chirp of each block (by default the interval comes from the error budget,
  :func:`retrace_choice`). In between, a path keeps its vertices and only its
  length follows its scatterer: ``dL = dp . (u_in + u_out)`` with ``u_in``, ``u_out``
  the unit vectors from the neighbouring vertices to the scattering point, and
  ``dp`` the scatterer's true displacement (``extrapolation: kinematic``) or its
  velocity at the trace times the elapsed time (``doppler``). The Doppler of each
  path is ``-v . (u_in + u_out) / lambda``: per limb, per spoke.
* **Clutter.** The static environment's monostatic returns (radar -> surfaces ->
  radar, ``PathSolver`` with specular reflection and refraction) are traced once and
  enter every chirp at zero Doppler.
* **Channels.** One trace from the radar's centre; each virtual channel adds the
  plane-wave delay of its antennas along the path's departure and arrival directions
  (Sionna's synthetic-array model).
* **Precision.** Sionna RT on a CPU is float32; path lengths are recomputed in float64
  from the traced vertices with the scatterer's exact position (the length is
  stationary in the reflection points, so their float32 rounding enters to second
  order only).

Labels stay those of the targets themselves (the analytic direct-path geometry):
ghosts from bounces are not labelled, and a target that no path reaches during a frame
(fully shadowed) gets no box in that frame; its row in the targets table stays.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from scipy import constants

from ..backend import PathSet, scene_scatterers
from ..core.paths import Paths
from ..core.synthesis import synthesize_if
from ..environment import cylinder_mesh, mesh_world, rectangle, rotation_matrix
from ..errors import ConfigError
from ..materials import ITU_MATERIALS, material_properties
from ..prediction import predict_errors
from ..scene import max_part_speed
from ..targets import PointTarget
from ..timing import chirp_offsets_s
from .llvm import RayTracingUnavailable, configure_llvm

#: Sionna RT's code of the scattering event on a sensing target (InteractionType.SENSING)
_SENSING = 16
#: a scattering point's stand-in mesh: a 1 mm cube far below the scene
_ANCHOR_DEPTH_M = 100.0

_SIONNA = None
#: scattering points per RCSSolver call (see _World.trace): a call costs ~15 ms plus its
#: rays, and pairs its legs quadratically; 432 takes one cyclist (423 points) in one call
#: (53 ms, 0.4 GB peak at 500 rays per point, against 83 ms in chunks of 144)
_CHUNK_POINTS = 432
#: ray-tracing settings used per frame only: changing them keeps the Sionna scene
_PER_FRAME_SETTINGS = {"retrace_every_chirps", "retrace_wavelengths", "extrapolation"}
#: Sionna's shoot-and-bounce keeps, per source, a hash table of the specular chains it
#: has found (SBCandidateGenerator.MIN_SPEC_COUNT_SIZE = 1e6 counters by default, times
#: its number of hash functions). For scattering points it is zeroed at every call:
#: 144 points x 4 x 1e6 counters is 2.3 GB of memset, 70 % of a cyclist trace. A
#: point's rays find a few dozen distinct chains in these scenes (at most one per
#: ray and depth), so 2^14 counters per point keep the chance of a false "seen
#: before" (a Bloom filter over 4 hashes) below (64 / 2^14)^4 ~ 2e-10 per chain; a
#: test checks that the paths found are the same as with Sionna's default.
_SPEC_COUNT_SIZE = 1 << 14


def _cuda_driver_present() -> bool:
    import ctypes.util
    import os

    return os.path.exists("/dev/nvidiactl") or ctypes.util.find_library("cuda") is not None


def import_sionna(device: str = "auto"):
    """Import Sionna RT once, choosing the Dr.Jit variant for ``device``.

    ``auto``: CUDA when Dr.Jit finds a GPU, else the CPU through LLVM (a suitable
    libLLVM is located first). Raises :class:`RayTracingUnavailable` naming what to
    install.
    """
    global _SIONNA
    if _SIONNA is not None:
        return _SIONNA
    # DRJIT_LIBLLVM_PATH must be set before Dr.Jit loads; a missing libLLVM only matters without CUDA
    llvm_error = None
    try:
        configure_llvm()
    except RayTracingUnavailable as exc:
        llvm_error = exc
        if device == "cpu" or not _cuda_driver_present():
            raise  # before Dr.Jit loads (it would print its own failure to stderr)
    try:
        import drjit as dr
        import mitsuba as mi
    except ImportError as exc:
        raise RayTracingUnavailable(f"fidelity: raytrace needs Sionna RT: pip install sionna-rt ({exc})") from None
    if mi.variant() is None:
        cuda = device != "cpu" and dr.has_backend(dr.JitBackend.CUDA)
        if device == "cuda" and not cuda:
            raise RayTracingUnavailable("raytrace.device: cuda was asked for but Dr.Jit finds no CUDA GPU; "
                                        "use auto or cpu")
        if cuda:
            mi.set_variant("cuda_ad_mono_polarized")
        else:
            if llvm_error is not None:
                raise llvm_error
            try:
                mi.set_variant("llvm_ad_mono_polarized")
            except Exception as exc:  # Dr.Jit fails to load libLLVM
                raise RayTracingUnavailable(f"Dr.Jit's CPU backend failed to start with "
                                            f"DRJIT_LIBLLVM_PATH; install libLLVM 19+ ({exc})") from None
    try:
        import sionna.rt as rt
        from sionna.rt import rcs
    except ImportError as exc:
        raise RayTracingUnavailable(f"fidelity: raytrace needs Sionna RT: pip install sionna-rt ({exc})") from None
    threads = cpu_thread_budget()
    if threads is not None and not mi.variant().startswith("cuda"):
        dr.set_thread_count(threads)
    _SIONNA = (rt, rcs, mi, dr)
    return _SIONNA


def cpu_thread_budget() -> int | None:
    """Threads for Dr.Jit's CPU (LLVM) pool: ``OMP_NUM_THREADS`` when it is set to a
    positive integer (Dask sets it to each worker's thread count), else None (Dr.Jit's
    default, one per core).

    Dr.Jit's pool otherwise takes every core in each process: two ray-tracing processes
    on two cores then ran 7x slower each than one alone (the compare reference: 0.93 s a
    frame alone, 6.2-6.6 s each side by side, 3.6x less work done in all; with one
    thread each, 1.1-1.4 s a frame each, 1.33x the work of the one process; 2026-12-18).
    """
    import os

    value = os.environ.get("OMP_NUM_THREADS", "").strip()
    return int(value) if value.isdigit() and int(value) > 0 else None


#: share of a scene's ``tolerance_db`` that the default re-tracing interval may use at
#: least (it takes what the fidelity level's predicted error leaves, if that is more)
RETRACE_BUDGET_SHARE = 0.25
#: mean |dB error| on the target region per radian of extrapolation phase error (the
#: largest at a block's edges, power-weighted RMS over the scatterers). A phase error
#: that repeats with every trace block modulates the slow-time signal: it moves power
#: into Doppler sidelobes n / k bins apart, whose level is linear in the phase, so
#: the error on a box (peak to 20 dB down) is too. Fitted as an upper envelope of
#: measured errors against tracing every chirp (tests/test_raytrace.py: a point
#: crossing at 30 m/s 2.2 m from the radar, a walker and a cyclist crossing at 3-4 m):
#: 0.28 dB at 0.18 rad, 2.1 dB at 0.75 rad for the point.
RETRACE_DB_PER_RAD = 3.0
#: candidate intervals (chirps per trace) are the frame's chirps halved until 1
_PREDICT_FRAMES = 5


def extrapolation_error_db(scene, every: int, *, relevance_db: float = 20.0) -> float:
    """Predicted mean error (dB, target region) of re-tracing every ``every`` chirps.

    Between traces a path keeps its vertices and its length follows its scatterer
    (see the module docstring). ``kinematic`` extrapolation uses the true
    displacement, so what it neglects is the turning of the path's directions:
    ``L(p) - [L(p_ref) + (p - p_ref) . w]``, second order in the displacement.
    ``doppler`` also neglects the change of the scatterer's velocity. Both are
    evaluated for the direct paths (a bounce path's unfolded length is longer, so
    its second-order term is smaller) over the first block of ``every`` chirps of up
    to 5 frames spread over the scene: the largest length error at the block's
    edges against its middle chirp, as a phase ``Phi = 2 pi dL / lambda``, RMS over
    the scatterers weighted by their received power (those within ``relevance_db``
    of the strongest), gives ``RETRACE_DB_PER_RAD * Phi``; the worst frame counts.
    """
    radar = scene.radar
    n = radar.chirps_per_frame
    every = max(1, min(int(every), n))
    if every == 1 or not scene.targets:
        return 0.0
    ref = every // 2
    cols = np.array([0, ref, every - 1]) * radar.chirp_interval_s
    dt = np.broadcast_to(cols, (radar.n_tx, 3))
    origin = np.asarray(radar.position_m, dtype=np.float64)
    frames = np.unique(np.linspace(0, scene.frames - 1, min(_PREDICT_FRAMES, scene.frames)).round().astype(int))
    doppler = scene.raytrace.extrapolation == "doppler"
    worst = 0.0
    for f in frames:
        groups, _, _ = scene_scatterers(scene, f * radar.frame_period_s, dt, with_velocity=doppler)
        pos = np.concatenate([g.positions_m[0] for g in groups], axis=-2)  # (3, n, 3)
        rcs = np.concatenate([np.broadcast_to(g.rcs_m2, g.positions_m.shape[:-1])[0] for g in groups], axis=-1)
        d = pos - origin
        r = np.linalg.norm(d, axis=-1)  # (3, n)
        length = 2.0 * r
        w = 2.0 * d[1] / np.maximum(r[1], 1e-9)[:, None]  # (n, 3): u_in + u_out of the direct path
        if doppler:
            vel = np.concatenate([g.velocities_mps[0] for g in groups], axis=-2)[1]
            step = np.einsum("nx,nx->n", vel, w)[None, :] * (cols - cols[1])[:, None]
        else:
            step = np.einsum("tnx,nx->tn", pos - pos[1], w)
        err = np.max(np.abs(length - (length[1] + step)), axis=0)  # (n,)
        power = rcs[1] / np.maximum(r[1], 1e-3) ** 4
        if not power.size or power.max() <= 0:
            continue
        wt = np.where(power >= power.max() * 10 ** (-relevance_db / 10), power, 0.0)
        phi = 2.0 * np.pi * err / radar.wavelength_m
        worst = max(worst, float(RETRACE_DB_PER_RAD * np.sqrt(np.sum(wt * phi**2) / wt.sum())))
    return worst


def retrace_choice(scene, prediction=None) -> tuple[int, str, float]:
    """Chirps per trace, why, and the predicted error (dB) of that choice.

    ``raytrace.retrace_every_chirps`` when set; else, when ``retrace_wavelengths`` is
    set, the most chirps over which no part moves more than that many wavelengths;
    else (the default) the most chirps, halving from a whole frame, whose predicted
    extrapolation error (:func:`extrapolation_error_db`) stays within what the
    scene's fidelity level leaves of ``tolerance_db`` by its own predicted error
    (the level ``fidelity: auto`` picks, when auto), and at least within
    ``RETRACE_BUDGET_SHARE`` of it.
    """
    radar, rt = scene.radar, scene.raytrace
    n = radar.chirps_per_frame
    if rt.retrace_every_chirps is not None:
        k = min(rt.retrace_every_chirps, n)
        return k, "set in the scene", extrapolation_error_db(scene, k)
    if rt.retrace_wavelengths is not None:
        vmax = 0.0
        for t in scene.targets:
            if isinstance(t, PointTarget):
                vmax = max(vmax, float(np.linalg.norm(t.velocity_mps)) + 0.5 * float(
                    np.linalg.norm(t.acceleration_mps2)) * radar.frame_period_s * scene.frames)
            else:
                vmax = max(vmax, max_part_speed(t))
        k = n if vmax == 0.0 else int(min(n, max(1, math.floor(
            rt.retrace_wavelengths * radar.wavelength_m / (vmax * radar.chirp_interval_s)))))
        return k, f"no part moves more than {rt.retrace_wavelengths:g} wavelengths between traces", \
            extrapolation_error_db(scene, k)
    pred = prediction if prediction is not None else predict_errors(scene)
    level = pred.pick(scene.tolerance_db)[0] if scene.fidelity == "auto" else scene.fidelity
    left = scene.tolerance_db - pred.errors_db[level]
    budget = max(left, RETRACE_BUDGET_SHARE * scene.tolerance_db)
    k = n
    while True:
        err = extrapolation_error_db(scene, k)
        if err <= budget or k == 1:
            break
        k = max(1, k // 2)
    share = (f"tolerance_db less {pred.errors_db[level]:.3f} dB predicted for {level}" if left > budget - 1e-12
             and left >= RETRACE_BUDGET_SHARE * scene.tolerance_db else f"{RETRACE_BUDGET_SHARE:g} of tolerance_db")
    return k, f"predicted {rt.extrapolation} extrapolation error {err:.4f} dB <= {budget:.3g} dB ({share})", err


_RETRACE_CACHE: dict[str, int] = {}


def retrace_interval(scene) -> int:
    """Chirps per trace (:func:`retrace_choice`), cached per scene."""
    key = scene.model_dump_json()
    if key not in _RETRACE_CACHE:
        if len(_RETRACE_CACHE) > 256:
            _RETRACE_CACHE.clear()
        _RETRACE_CACHE[key] = retrace_choice(scene)[0]
    return _RETRACE_CACHE[key]


@dataclass
class _Legs:
    """Traced target paths at one instant (n paths)."""

    point: np.ndarray  # (n,) scatterer index
    coef: np.ndarray  # (n,) complex, Sionna's coefficient for a unit-RCS point
    length_m: np.ndarray  # (n,) float64 path length at the trace positions
    w: np.ndarray  # (n, 3) u_in + u_out at the scattering point
    dep: np.ndarray  # (n, 3) departure direction at the radar (transmit leg)
    arr: np.ndarray  # (n, 3) direction from the radar to the last vertex (receive leg)
    dep_direct: np.ndarray  # (n,) bool: the transmit leg goes straight to the scatterer
    arr_direct: np.ndarray  # (n,) bool: the receive leg comes straight from the scatterer

    @staticmethod
    def empty() -> _Legs:
        z3 = np.zeros((0, 3))
        no = np.zeros(0, bool)
        return _Legs(np.zeros(0, np.int64), np.zeros(0, complex), np.zeros(0), z3, z3, z3, no, no)

    def select(self, keep: np.ndarray) -> _Legs:
        return _Legs(*(getattr(self, f.name)[keep] for f in fields(self)))

    @staticmethod
    def concatenate(parts: list[_Legs]) -> _Legs:
        return _Legs(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(_Legs)))


def _leg_gains(radar, legs: _Legs, positions: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Two-way pattern gain (..., n) of each path at the scatterers' ``positions``
    (..., n, 3): transmit along the departure direction, receive along the arrival
    direction. Between traces a path keeps its vertices, so a leg straight to or from
    its scatterer turns with it and one via a bounce keeps its direction; a scatterer
    that sweeps across the lobe between traces then keeps its gain exact."""
    los = positions - origin
    dep = np.where(legs.dep_direct[:, None], los, legs.dep)
    arr = np.where(legs.arr_direct[:, None], los, legs.arr)
    return radar.pattern_gain(dep) * radar.pattern_gain(arr)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-15)


def _valid_paths(p) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The valid paths of a Sionna ``Paths`` (single antennas, synthetic arrays) as numpy:
    coefficient (n,), delay (n,), interaction types and primitives (depth, n), vertices
    (depth, n, 3) in float64."""
    valid = np.asarray(p.valid).reshape(-1).astype(bool)
    ar, ai = p.a
    coef = (np.asarray(ar, dtype=np.float64) + 1j * np.asarray(ai, dtype=np.float64)).reshape(-1)[valid]
    tau = np.asarray(p.tau, dtype=np.float64).reshape(-1)[valid]
    depth = int(np.asarray(p.interactions).shape[0])
    inter = np.asarray(p.interactions).reshape(depth, -1)[:, valid]
    prim = np.asarray(p.primitives).reshape(depth, -1)[:, valid]
    vert = np.asarray(p.vertices, dtype=np.float64).reshape(depth, -1, 3)[:, valid]
    return coef, tau, inter, prim, vert


def _chain(vert: np.ndarray, n_int: np.ndarray, radar_pos: np.ndarray):
    """Geometry of monostatic paths radar -> v_0 .. v_{m-1} -> radar.

    ``vert`` (depth, n, 3) with ``n_int`` (n,) interactions per path (the entries past
    them are unused). Returns the vertex chain (depth + 1, n, 3) starting at the radar
    with unused entries set to it, the path lengths (n,), and the unit departure (to
    v_0) and arrival (to v_{m-1}) directions at the radar (n, 3).
    """
    depth, n = vert.shape[:2]
    radar = np.broadcast_to(radar_pos, (1, n, 3))
    chain = np.concatenate([radar, vert], axis=0)
    chain = np.where((np.arange(depth + 1)[:, None] > n_int)[..., None], radar_pos, chain)
    seg = np.diff(np.concatenate([chain, radar], axis=0), axis=0)
    length = np.sum(np.linalg.norm(seg, axis=-1), axis=0)
    dep = _unit(vert[0] - radar_pos)
    arr = _unit(vert[np.maximum(n_int - 1, 0), np.arange(n)] - radar_pos)
    return chain, length, dep, arr


class _World:
    """A Sionna RT scene for one place: environment, radar position and scattering points.

    It depends on the scene's geometry only (`RaytraceBackend._world_key`), so the
    sequences of one drawn place share it whatever their targets and front ends: the
    scattering points' sensing target is resized (`use_points`) when a sequence has
    another number of them, and the static paths' IF samples are kept per radar.
    """

    def __init__(self, scene, n_points: int):
        rt, rcs, mi, dr = import_sionna(scene.raytrace.device)
        self.mi, self.dr, self.rt, self.rcs_mod = mi, dr, rt, rcs
        self.scene = scene
        radar = scene.radar
        self.radar_pos = np.asarray(radar.position_m, dtype=np.float64)
        s = rt.load_scene()  # empty
        s.frequency = radar.carrier_frequency_hz
        arr = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization=scene.raytrace.polarization)
        s.tx_array, s.rx_array = arr, arr
        self._tmp = tempfile.TemporaryDirectory(prefix="fmcw_sim_rt_")
        objects = self._environment_objects(rt, mi)
        if objects:
            s.edit(add=objects)
        p = [float(x) for x in self.radar_pos]
        s.add(rt.Transmitter("radar_tx", position=mi.Point3f(*p)))
        s.add(rt.Receiver("radar_rx", position=mi.Point3f(*p)))
        self.sionna_scene = s
        self.anchor = self.radar_pos - np.array([0.0, 0.0, _ANCHOR_DEPTH_M])
        self.n_points = 0
        #: scattering points per RCSSolver call (0 until targets are traced)
        self.chunk = 0
        self.model = None
        self._target = None
        self.solver = rcs.RCSSolver()
        self._clutter = None
        #: IF samples of the static paths per radar (RaytraceBackend.static_cube)
        self.static_cubes: dict[str, np.ndarray] = {}
        self.use_points(n_points)

    def use_points(self, n_points: int) -> None:
        """Make the sensing target hold the scattering points of a scene with ``n_points``.

        Points per RCSSolver call: its leg pairing is quadratic in the points of a call,
        so a scene with fewer than `_CHUNK_POINTS` points is traced in one call of its
        own size. Resizing swaps the sensing target (a rebuild of the Mitsuba scene,
        milliseconds); the environment and its static paths stay.
        """
        self.n_points = n_points
        chunk = min(n_points, _CHUNK_POINTS)
        if chunk == self.chunk or not n_points:
            return
        mi, dr, rcs = self.mi, self.dr, self.rcs_mod

        def unit_rcs(k_i, k_s, seed):
            return dr.ones(mi.Float, dr.width(k_i))

        self.chunk = chunk
        self.model = rcs.ScatteringModel(self._points(np.zeros((chunk, 3)) + self.radar_pos + [1.0, 0, 0]),
                                         rcs=unit_rcs, cpm=rcs.ConstantCPM())
        target = rcs.SensingTarget(name=f"fmcw_sim_targets_{chunk}", scattering_model=self.model, length=1e-3,
                                   width=1e-3, height=1e-3, position=mi.Point3f(*[float(x) for x in self.anchor]))
        old = self._target
        self.sionna_scene.edit(add=[target], remove=[old] if old is not None else None)
        if old is not None:  # its radio material, which Sionna keeps (and whose name a later resize reuses)
            self.sionna_scene.remove(old.radio_material.name)
        self._target = target

    # ------------------------------------------------------------------ environment
    def _material(self, rt, name: str, thickness: float, scattering: float, cache: dict):
        key = (name, round(thickness, 9), round(scattering, 9))
        if key in cache:
            return cache[key]
        env = self.scene.environment
        uid = f"{name}_{len(cache)}"
        if name in ITU_MATERIALS and name not in env.materials:
            mat = rt.ITURadioMaterial(uid, name, thickness=thickness, scattering_coefficient=scattering)
        else:
            mp = material_properties(name, self.scene.radar.carrier_frequency_hz, env.materials)
            mat = rt.RadioMaterial(uid, thickness=thickness, relative_permittivity=mp.relative_permittivity,
                                   conductivity=mp.conductivity_s_per_m, scattering_coefficient=scattering)
        cache[key] = mat
        return mat

    def _environment_objects(self, rt, mi) -> list:
        import trimesh

        env = self.scene.environment
        if env is None or env.is_empty:
            return []
        out, cache = [], {}
        tmp = Path(self._tmp.name)

        def add(name, verts, faces, surface, thickness):
            path = tmp / f"{name}.ply"
            trimesh.Trimesh(vertices=verts, faces=faces, process=False).export(str(path))
            mat = self._material(rt, surface.material, thickness, surface.scattering_coefficient, cache)
            out.append(rt.SceneObject(fname=str(path), name=name, radio_material=mat))

        if env.ground is not None:
            g = env.ground
            size = g.size_m or max(50.0, 4.0 * self.scene.radar.max_range_m)
            centre = np.array([self.radar_pos[0], self.radar_pos[1], g.height_m])
            v, f = rectangle(centre, size, size, (1, 0, 0), (0, 1, 0))
            add("ground", v, f, g, g.thickness_m)
        for i, w in enumerate(env.walls):
            r = rotation_matrix(w.orientation_deg)
            v, f = rectangle(w.position_m, w.size_m[0], w.size_m[1], r[:, 0], r[:, 2])
            add(f"wall_{i}", v, f, w, w.thickness_m)
        for i, b in enumerate(env.boxes):
            m = trimesh.creation.box(extents=b.size_m)
            v = np.asarray(m.vertices) @ rotation_matrix(b.orientation_deg).T + np.asarray(b.position_m)
            add(f"box_{i}", v, np.asarray(m.faces), b, 10.0)  # a closed solid: thickness unused
        for i, c in enumerate(env.cylinders):
            v, f = cylinder_mesh(c, facing=self.radar_pos[:2])  # a face toward the radar: its specular point
            add(f"cylinder_{i}", v, f, c, 10.0)  # a closed solid: thickness unused
        for i, m in enumerate(env.meshes):
            try:
                v, f = mesh_world(m, Path(self.scene.base_dir))
            except ValueError as exc:
                raise ConfigError(f"environment.meshes[{i}].file", str(exc)) from None
            add(f"mesh_{i}", v, f, m, 10.0)
        return out

    # ------------------------------------------------------------------ targets
    def _points(self, world: np.ndarray):
        lcs = (np.asarray(world, dtype=np.float64) - self.anchor).astype(np.float32)
        return self.mi.Point3f(lcs[:, 0], lcs[:, 1], lcs[:, 2])

    def trace(self, positions: np.ndarray, seed: int) -> _Legs:
        """Paths radar -> ... -> scattering point -> ... -> radar for points at ``positions`` (n, 3).

        Traced ``chunk`` points per solver call (RCSSolver pairs every transmit leg with
        every receive leg of a call before keeping those that share a point, which is
        quadratic in the points of the call: a 423-point cyclist beside a wall has 4
        legs per point, 2.9e6 pairs in one call). The last chunk is padded with copies
        of its last point, whose paths are dropped.
        """
        n = positions.shape[0]
        parts = []
        for c, start in enumerate(range(0, n, self.chunk)):
            idx = np.arange(start, start + self.chunk)
            real = idx < n
            legs = self._trace_chunk(positions[np.minimum(idx, n - 1)], seed * 7919 + c)
            legs = legs.select(real[legs.point])
            legs.point = idx[legs.point]  # chunk-local -> scene scatterer index
            parts.append(legs)
        return _Legs.concatenate(parts)

    def _trace_chunk(self, positions: np.ndarray, seed: int) -> _Legs:
        from sionna.rt.path_solvers.sb_candidate_generator import SBCandidateGenerator

        rt_cfg = self.scene.raytrace
        self.model.spst.lcs_positions = self._points(positions)
        saved = SBCandidateGenerator.MIN_SPEC_COUNT_SIZE
        SBCandidateGenerator.MIN_SPEC_COUNT_SIZE = _SPEC_COUNT_SIZE  # see _SPEC_COUNT_SIZE
        try:
            p = self.solver(self.sionna_scene, max_depth=rt_cfg.max_depth, samples_per_sp=rt_cfg.samples_per_point,
                            buffer_size_per_sp=max(64, 8 * 4**rt_cfg.max_depth), synthetic_array=True, seed=seed)
        finally:
            SBCandidateGenerator.MIN_SPEC_COUNT_SIZE = saved
        coef, _, inter, prim, vert = _valid_paths(p)
        depth, n = inter.shape
        cols = np.arange(n)
        j = np.argmax(inter == _SENSING, axis=0)  # depth index of the scattering event
        point = prim[j, cols].astype(np.int64)
        n_int = np.sum(inter != 0, axis=0)
        sp = positions[point]  # exact (float64) scattering-point positions
        vert[j, cols] = sp
        chain, length, dep, arr = _chain(vert, n_int, self.radar_pos)
        prev = chain[j, cols]  # vertex before the scattering point (radar when j == 0)
        nxt = np.where((j + 1 < n_int)[:, None], vert[np.minimum(j + 1, depth - 1), cols], self.radar_pos)
        w = _unit(sp - prev) + _unit(sp - nxt)
        return _Legs(point, coef, length, w, dep, arr, j == 0, j == n_int - 1)

    # ------------------------------------------------------------------ clutter
    def clutter(self):
        """Static monostatic paths of the environment: (coef, length_m, dep, arr), cached."""
        if self._clutter is not None:
            return self._clutter
        env, cfg = self.scene.environment, self.scene.raytrace
        empty = (np.zeros(0, complex), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
        if env is None or env.is_empty or not cfg.clutter:
            self._clutter = empty
            return empty
        solver = self.rt.PathSolver(deterministic=cfg.clutter_diffuse)
        p = solver(self.sionna_scene, max_depth=cfg.clutter_max_depth, samples_per_src=cfg.clutter_samples,
                   max_num_paths_per_src=max(100_000, 2 * cfg.clutter_samples), los=False,
                   specular_reflection=True, diffuse_reflection=cfg.clutter_diffuse, refraction=True,
                   synthetic_array=True, seed=self.scene.seed)
        coef, tau, inter, _, vert = _valid_paths(p)
        _, length, dep, arr = _chain(vert, np.sum(inter != 0, axis=0), self.radar_pos)
        # float32 vertices on a flat mirror: fall back to tau where the two disagree badly
        length = np.where(np.abs(length - tau * constants.c) < 1e-3, length, tau * constants.c)
        self._clutter = (coef, length, dep, arr)
        return self._clutter


class RaytraceBackend:
    """Paths from Sionna RT (see the module docstring). One instance per scene render:
    the Sionna scene is built on first use and reused for every frame."""

    name = "raytrace"
    supports_environment = True

    def __init__(self, device: str = "auto"):
        import_sionna(device)  # fail here, before any output is opened, when the ray tracer cannot run
        self._world: _World | None = None  # the one used last
        self._worlds: dict[str, _World] = {}

    @staticmethod
    def _world_key(scene) -> str:
        """What the Sionna scene depends on: the radar's carrier, position and maximum
        range (the ground's size), the environment, the ray-tracing settings and the
        seed of diffuse clutter phases. Not the targets, nor the rest of the front end
        (antenna patterns, noise, impairments enter after the trace): the sequences of
        one drawn place share one scene."""
        radar = scene.radar
        env = scene.environment.model_dump_json() if scene.environment is not None else ""
        seed = scene.seed if scene.raytrace.clutter_diffuse else None
        settings = scene.raytrace.model_dump_json(exclude=_PER_FRAME_SETTINGS)
        where = repr((float(radar.carrier_frequency_hz), tuple(float(x) for x in radar.position_m),
                      float(radar.max_range_m)))
        return "|".join((where, env, settings, scene.base_dir, str(seed)))

    #: Sionna scenes kept per backend (a dataset renders its places one after another)
    MAX_WORLDS = 4

    def _world_for(self, scene, n_points: int | None = None) -> _World:
        """The world of ``scene``'s place, its sensing target sized for ``n_points``
        (None: as it is, or for no targets when it is new)."""
        key = self._world_key(scene)
        if key not in self._worlds:
            if len(self._worlds) >= self.MAX_WORLDS:
                self._worlds.pop(next(iter(self._worlds)))  # the oldest
            self._worlds[key] = _World(scene, n_points or 0)
        world = self._world = self._worlds[key]
        if n_points is not None:
            world.use_points(n_points)
        return world

    def paths(self, scene, t0_s: float, dt_s: np.ndarray | None = None, *, with_velocity: bool = True,
              state_index: int | None = None, include_static: bool = True, rcs_hold: int = 1) -> PathSet:
        """Ray-traced paths at the instants ``t0_s + dt_s`` (default: every chirp of the
        frame starting at ``t0_s``); see the module docstring. ``include_static``:
        append the environment's static paths (the same at every instant; the cube
        levels synthesise them once with `static_cube` instead). Paths are not
        split by target (``owners`` are empty slices); ``visible`` names the targets
        that at least one path reaches.

        Parameters
        ----------
        scene : Scene
        t0_s : float
            Start time in s.
        dt_s : ndarray, shape (n_tx, n_times), optional
            Offsets in s (default the chirp starts).
        with_velocity : bool
            Accepted for the interface; the ray tracer always uses velocities.
        state_index : int, optional
            Also return the targets' states at ``dt_s[0, state_index]``.
        include_static : bool
            Append the static paths.
        rcs_hold : int
            As the analytic backend's.

        Returns
        -------
        PathSet
            Amplitude (sqrt(W)), delay (s) and Doppler (Hz), shapes (n_channels,
            n_times, n_paths).
        """
        radar = scene.radar
        dt = chirp_offsets_s(radar) if dt_s is None else np.asarray(dt_s, dtype=np.float64)
        n_tx, n_t = dt.shape
        groups, owners, states = scene_scatterers(scene, t0_s, dt, with_velocity=True, state_index=state_index,
                                                  rcs_hold=rcs_hold)
        pos = np.concatenate([g.positions_m for g in groups], axis=-2) if groups else np.zeros((n_tx, n_t, 0, 3))
        vel = np.concatenate([g.velocities_mps for g in groups], axis=-2) if groups else np.zeros_like(pos)
        rcs = (np.concatenate([np.broadcast_to(g.rcs_m2, g.positions_m.shape[:-1]) for g in groups], axis=-1)
               if groups else np.zeros(pos.shape[:-1]))
        world = self._world_for(scene, pos.shape[-2])
        tx, rx = radar.antenna_positions_m()
        d_tx = tx - world.radar_pos  # (n_tx, 3)
        d_rx = rx - world.radar_pos  # (n_rx, 3)
        n_rx = d_rx.shape[0]
        scale = math.sqrt(radar.tx_power_w) * radar.antenna_gain_linear
        lam, c = radar.wavelength_m, constants.c
        blocks = self._blocks(scene, dt)
        parts_a, parts_tau, parts_fd = [], [], []
        seen = np.zeros(pos.shape[-2], dtype=bool)  # scatterers with at least one path
        for b, (cols, ref) in enumerate(blocks):
            # trace at the reference column (transmitter 0's chirp there)
            t_ref_tx0 = dt[0, ref]
            ref_pos, ref_vel = pos[0, ref], vel[0, ref]  # (n_scatterers, 3)
            legs = world.trace(ref_pos, seed=b + 1) if pos.shape[-2] else _Legs.empty()
            k = legs.point
            seen[k] = True
            whole = len(cols) == n_t  # one block for every instant: no column gather
            P = pos[:, :, k] if whole else pos[:, cols][:, :, k]  # (n_tx, nb, n, 3)
            if scene.raytrace.extrapolation == "kinematic":
                V = vel[:, :, k] if whole else vel[:, cols][:, :, k]
                dL = np.einsum("tbnx,nx->tbn", P - ref_pos[k], legs.w)
                fd = -np.einsum("tbnx,nx->tbn", V, legs.w) / lam
            else:
                rate = np.einsum("nx,nx->n", ref_vel[k], legs.w)  # dL/dt at the trace
                dL = rate * (dt[:, cols] - t_ref_tx0)[..., None]
                fd = np.broadcast_to(-rate / lam, dL.shape)
            tau = (legs.length_m + dL) / c  # (n_tx, nb, n)
            r = rcs[:, :, k] if whole else rcs[:, cols][:, :, k]
            amp = scale * legs.coef * np.sqrt(np.maximum(r, 0.0))
            if radar.antenna_pattern != "isotropic":
                amp = amp * np.sqrt(_leg_gains(radar, legs, P, world.radar_pos))
            # channel k*n_rx + m: plane-wave offsets of each antenna along the path's end directions
            off_tx = -(d_tx @ legs.dep.T) / c  # (n_tx, n)
            off_rx = -(d_rx @ legs.arr.T) / c  # (n_rx, n)
            tau_ch = tau[:, None] + off_tx[:, None, None, :] + off_rx[None, :, None, :]
            nb = len(cols)
            parts_tau.append(tau_ch.reshape(n_tx * n_rx, nb, -1))
            # every receiver of transmitter t shares its amplitude and Doppler
            parts_a.append(amp if n_rx == 1 else np.repeat(amp, n_rx, axis=0))
            parts_fd.append(np.ascontiguousarray(fd) if n_rx == 1 else np.repeat(fd, n_rx, axis=0))
        if len(blocks) == 1:  # one trace for all the instants: nothing to merge
            amp, tau, fd = parts_a[0], parts_tau[0], parts_fd[0]
        else:
            # target paths differ in number between blocks: pad to a common width with zero amplitude
            width = max(x.shape[-1] for x in parts_a)

            def pad(x):
                return np.pad(x, ((0, 0), (0, 0), (0, width - x.shape[-1])))

            order = np.argsort(np.concatenate([cols for cols, _ in blocks]))
            amp = np.concatenate([pad(x) for x in parts_a], axis=1)[:, order]
            tau = np.concatenate([pad(x) for x in parts_tau], axis=1)[:, order]
            fd = np.concatenate([pad(x) for x in parts_fd], axis=1)[:, order]
        target = Paths(amp, tau, fd)
        visible = frozenset(i for i, sl in enumerate(owners) if seen[sl].any())
        no_owners = [slice(0, 0)] * len(owners)  # bounce paths are not split by target
        if not include_static:
            return PathSet(target, no_owners, visible, states)
        clutter = self._clutter_paths(world, radar, d_tx, d_rx, n_t, scale)
        return PathSet(Paths.concatenate([target, clutter], radar.n_channels, n_t), no_owners, visible, states)

    def static_cube(self, scene) -> np.ndarray:
        """IF samples of the static environment, (n_channels, 1, n_samples): a static
        path's beat signal is the same at every chirp. Computed once per scene.

        Parameters
        ----------
        scene : Scene

        Returns
        -------
        ndarray of complex, shape (n_channels, 1, n_samples)
            In sqrt(W).
        """
        radar = scene.radar
        world = self._world_for(scene)
        key = radar.to_json()
        if key not in world.static_cubes:
            tx, rx = radar.antenna_positions_m()
            scale = math.sqrt(radar.tx_power_w) * radar.antenna_gain_linear
            p = self._clutter_paths(world, radar, tx - world.radar_pos, rx - world.radar_pos, 1, scale)
            if len(world.static_cubes) >= 16:  # a place's sequences each draw a front end
                world.static_cubes.pop(next(iter(world.static_cubes)))
            world.static_cubes[key] = synthesize_if(p.amplitude, p.delay_s, p.doppler_hz,
                                                    n_samples=radar.samples_per_chirp,
                                                    carrier_frequency_hz=radar.carrier_frequency_hz,
                                                    slope_hz_per_s=radar.slope_hz_per_s,
                                                    sample_rate_hz=radar.sample_rate_hz, sampling=radar.sampling)
        return world.static_cubes[key]

    def static_paths(self, scene) -> Paths | None:
        """The static environment's paths (n_channels, 1, n): what `static_cube` synthesises.

        Parameters
        ----------
        scene : Scene

        Returns
        -------
        Paths or None
            None when the scene has none.
        """
        radar = scene.radar
        world = self._world_for(scene)
        tx, rx = radar.antenna_positions_m()
        scale = math.sqrt(radar.tx_power_w) * radar.antenna_gain_linear
        p = self._clutter_paths(world, radar, tx - world.radar_pos, rx - world.radar_pos, 1, scale)
        return p if p.n_paths else None

    @staticmethod
    def _blocks(scene, dt: np.ndarray) -> list[tuple[np.ndarray, int]]:
        """Columns of ``dt`` grouped into trace blocks: (columns, reference column)."""
        radar = scene.radar
        k = retrace_interval(scene)
        chirp = np.floor(dt[0] / radar.chirp_interval_s + 1e-6).astype(np.int64)  # chirp of each column
        block = chirp // k
        out = []
        for b in np.unique(block):
            cols = np.flatnonzero(block == b)
            mid_chirp = b * k + (min(k, radar.chirps_per_frame - b * k)) // 2
            ref = cols[np.argmin(np.abs(chirp[cols] - mid_chirp))]
            out.append((cols, int(ref)))
        return out

    @staticmethod
    def _clutter_paths(world: _World, radar, d_tx, d_rx, n_t: int, scale: float) -> Paths:
        coef, length, dep, arr = world.clutter()
        n_tx, n_rx = d_tx.shape[0], d_rx.shape[0]
        c = constants.c
        tau = length / c - (d_tx @ dep.T)[:, None, :] / c - (d_rx @ arr.T)[None, :, :] / c  # (n_tx, n_rx, n)
        tau = np.broadcast_to(tau.reshape(n_tx * n_rx, 1, -1), (n_tx * n_rx, n_t, coef.size))
        g_dep, g_arr = radar.pattern_gain(dep), radar.pattern_gain(arr)
        amp = np.broadcast_to(scale * coef * (1.0 if g_dep is None else np.sqrt(g_dep * g_arr)), tau.shape)
        return Paths(np.ascontiguousarray(amp), np.ascontiguousarray(tau), np.zeros(tau.shape))
