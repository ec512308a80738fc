"""Checkpoint and restart of a soilbag run.

After every ``every``-th committed increment `Checkpointer` writes ``DIR/checkpoint.npz``
atomically (rank 0 writes ``checkpoint.npz.tmp``, fsyncs it and renames it over the old
file, so a killed run always leaves a complete checkpoint). It holds everything needed to
continue the run exactly:

* the step controller (`StepperState`: u2 reached, next step, last step) and the step log;
* the history rows (`SoilbagState`) written so far;
* per cell, keyed by the original (input) cell index, so the file does not depend on the
  number of MPI ranks: the quadrature state of `QuadratureLawProblem.state_arrays` (every
  state variable the law declares, by its name: for the laws here the stress in Pa and
  Pa m and the void ratio; the last strain increment) and the cell dof values of
  its Functions (u in m, omega in rad, the last increment dw, which is the next Newton
  guess), and those of the bag (e.g. the interlocked bag's plastic strain; the frictional
  bag's relative displacement and the rate of its last increment, its next Newton guess:
  a Function a component names among ``optional_functions`` may be missing from an
  older checkpoint and is then read as zero);
* the bag scalars (frictionless: L0, L_free, L_n in m, T_n in N/m, eps_p);
* the frictional bag's values at the points of its facet submesh (committed slip,
  external pressure of the friction limit, active set), one row per point keyed by the
  initial coordinates of the point and of its facet's midpoint;
* the current mesh coordinates (updated Lagrangian), keyed by the input node index,
  with the reference coordinates and the cell-node connectivity to check on restart
  that the rebuilt mesh is the same;
* the resolved scene, checked against the restarted one (the [output] keys may change).

`load` restores a freshly built scene from it. With the same number of ranks the
continued run repeats the uninterrupted one bit for bit; with another number it agrees to
the solver tolerance (the partition changes the order of the parallel sums).

`StopRequest` turns SIGINT/SIGTERM into a request that the `Checkpointer` honours after
the current increment: it writes a checkpoint (if that increment had none) and raises
`RunInterrupted`. A second signal interrupts at once (the last checkpoint stays valid).
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import time
import zipfile
from pathlib import Path

import numpy as np
from mpi4py import MPI

from .fem.stepping import StepperState

FILE = "checkpoint.npz"
FORMAT = 3   # 2: the platens (position, friction anchors) and the load-program stage;
             # 3: the material-point state under the law's variable names
META_KEYS = ("format", "scene", "ranks", "stepper", "scalars", "history", "log")
ARRAY_KEYS = ("reference_x", "reference_cells", "geometry_x")


class CheckpointError(ValueError):
    """No usable checkpoint, or one that does not belong to the restarted set-up."""


class RunInterrupted(Exception):
    """The run stopped on a signal after a checkpointed increment."""

    def __init__(self, signum: int, u2: float, directory: Path):
        self.signum = signum
        self.u2 = u2
        self.directory = Path(directory)
        super().__init__(f"stopped by {signal.Signals(signum).name} after the increment to "
                         f"u2 = {u2 * 100:.3f} cm; continue with: soilbag run --restart "
                         f"{self.directory}")


class StopRequest:
    """Context manager: SIGINT and SIGTERM set ``signum`` (first signal) or raise
    KeyboardInterrupt (second signal); the old handlers come back on exit."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, echo=None):
        self.signum = 0
        self.echo = echo
        self._old = {}

    def _handle(self, signum, frame):
        if self.signum:
            raise KeyboardInterrupt
        self.signum = signum
        if self.echo:
            self.echo(f"{signal.Signals(signum).name}: stopping after the current increment "
                      "(send it again to stop at once)")

    def __enter__(self):
        self._old = {s: signal.signal(s, self._handle) for s in self.SIGNALS}
        return self

    def __exit__(self, *exc):
        for s, handler in self._old.items():
            signal.signal(s, handler)
        return False


# ---------------------------------------------------------------------------------------
# per-cell layout (independent of the partition)
# ---------------------------------------------------------------------------------------

def _components(scene) -> dict:
    """The parts of a `Soilbag` with a checkpoint interface."""
    return {"problem": scene.problem, "bag": scene.bag, "platens": scene.platens}


def _owned_cells(msh):
    """Original indices of the owned cells and the global number of cells."""
    imap = msh.topology.index_map(msh.topology.dim)
    return np.asarray(msh.topology.original_cell_index[: imap.size_local]), imap.size_global


def _cell_values(f, n_cells):
    """Dof values of Function f per local cell: (n_cells, dofs per cell, block size)."""
    V = f.function_space
    bs = V.dofmap.bs
    return f.x.array.reshape(-1, bs)[V.dofmap.list[:n_cells]]


def _gather_rows(comm, index, values, n_rows):
    """Rows ``values`` of global rows ``index`` of all ranks, assembled on rank 0."""
    parts = comm.gather((np.asarray(index), np.asarray(values)), root=0)
    if comm.rank != 0:
        return None
    out = np.empty((n_rows,) + parts[0][1].shape[1:], dtype=parts[0][1].dtype)
    for idx, val in parts:
        out[idx] = val
    return out


def _facet_point_arrays(comm, comp, facet_points) -> dict:
    """The owned values of ``facet_points`` (``keys``: one row per point, ``functions``:
    Functions with one value per point, as `FrictionalBag.state_arrays` gives them) of
    all ranks, concatenated on rank 0 (None elsewhere), under ``facet_points.<comp>.``."""
    functions = facet_points["functions"]
    first = next(iter(functions.values()))
    owned = first.function_space.dofmap.index_map.size_local * first.function_space.dofmap.bs
    parts = {"keys": facet_points["keys"][:owned],
             **{name: f.x.array[:owned] for name, f in functions.items()}}
    out = {}
    for name, values in parts.items():
        gathered = comm.gather(np.asarray(values), root=0)
        out[f"facet_points.{comp}.{name}"] = (np.concatenate(gathered)
                                              if comm.rank == 0 else None)
    return out


def _load_facet_points(arrays, comp, facet_points, directory) -> None:
    """Set the Functions of ``facet_points`` from the stored values, point by point by
    their keys (the partition may differ from the checkpoint's). A function named in
    ``facet_points["optional"]`` that the checkpoint lacks (written before it existed) is
    set to zero."""
    prefix = f"facet_points.{comp}."
    if prefix + "keys" not in arrays:
        raise CheckpointError(f"checkpoint in {directory} lacks {prefix}keys")
    row = {tuple(k): i for i, k in enumerate(arrays[prefix + "keys"])}
    try:
        rows = np.array([row[tuple(k)] for k in facet_points["keys"]], dtype=np.int64)
    except KeyError as err:
        raise CheckpointError(f"checkpoint in {directory}: no stored point of {comp} at "
                              f"{err.args[0]} (another bag?)") from None
    optional = facet_points.get("optional", ())
    for name, f in facet_points["functions"].items():
        if prefix + name not in arrays and name in optional:
            f.x.array[:] = 0.0
            continue
        if prefix + name not in arrays:
            raise CheckpointError(f"checkpoint in {directory} lacks {prefix}{name}")
        f.x.array[:] = arrays[prefix + name][rows]
        f.x.scatter_forward()


def _geometry(msh):
    """(input node indices of the local nodes, their coordinates, the number of nodes)."""
    gi = np.asarray(msh.geometry.input_global_indices)
    n = msh.comm.allreduce(int(gi.max()) + 1 if gi.size else 0, op=MPI.MAX)
    return gi, msh.geometry.x, n


def _jsonable(value):
    return value.item() if hasattr(value, "item") else value


# ---------------------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------------------

class Checkpointer:
    """Callable ``(stepper_state, log)`` for `Soilbag.run`: writes DIR/checkpoint.npz after
    increments ``every``, 2 ``every``, ... of the run (0: only when stopping on a signal) and stops the run
    on a `StopRequest`. ``scene_dict``: the resolved scene, stored for the restart check.

    ``count``, ``seconds`` and ``size`` (bytes of the last file) measure its cost."""

    def __init__(self, scene, directory, scene_dict, every=1, stop: StopRequest | None = None,
                 reference=None):
        if every < 0:
            raise ValueError(f"checkpoint every must be >= 0, got {every}")
        self.scene = scene
        self.directory = Path(directory)
        self.scene_dict = scene_dict
        self.every = every
        self.stop = stop
        self.count = 0
        self.seconds = 0.0
        self.size = 0
        msh = scene.problem.mesh
        self.comm = msh.comm
        # reference (coordinates, cells): measured now, before any mesh motion (kept on
        # rank 0), or as loaded on a restart (given on every rank)
        self.reference = _reference(msh) if reference is None else reference

    def __call__(self, state: StepperState, log) -> None:
        increments = len(self.scene.history) - 1    # after the equilibration
        written = False
        if self.every and increments % self.every == 0:
            self.write(state, log)
            written = True
        signum = self.comm.allreduce(self.stop.signum if self.stop else 0, op=MPI.MAX)
        if signum:
            if not written:
                self.write(state, log)
            raise RunInterrupted(signum, state.lam, self.directory)

    def finish(self, state: StepperState, log) -> None:
        """At the end of a run that reached its final load: write its end state unless
        the last increment was written already (a restart of a finished run then starts
        from its end, and the end state is on disk whatever ``every`` is)."""
        if self.every and (len(self.scene.history) - 1) % self.every != 0:
            self.write(state, log)

    def write(self, state: StepperState, log) -> Path:
        """Write the checkpoint of the committed state (collective)."""
        t0 = time.perf_counter()
        scene = self.scene
        msh = scene.problem.mesh
        comm = self.comm
        orig, n_cells = _owned_cells(msh)
        arrays = {}
        scalars = {}
        for comp, obj in _components(scene).items():
            st = obj.state_arrays()
            for name, values in st.get("points", {}).items():
                per_cell = np.asarray(values).reshape(orig.size, -1, np.shape(values)[-1])
                arrays[f"points.{comp}.{name}"] = _gather_rows(comm, orig, per_cell, n_cells)
            for name, f in st.get("functions", {}).items():
                arrays[f"functions.{comp}.{name}"] = _gather_rows(
                    comm, orig, _cell_values(f, orig.size), n_cells)
            if (fp := st.get("facet_points")) is not None:
                arrays.update(_facet_point_arrays(comm, comp, fp))
            scalars[comp] = {k: _jsonable(v) for k, v in st.get("scalars", {}).items()}
        gi, x, n_nodes = _geometry(msh)
        arrays["geometry_x"] = _gather_rows(comm, gi, x, n_nodes)
        path = self.directory / FILE
        if comm.rank == 0:
            meta = dict(format=FORMAT, scene=self.scene_dict, ranks=comm.size,
                        stepper=dataclasses.asdict(state),
                        scalars=scalars,
                        history=[{k: _jsonable(v) for k, v in st.__dict__.items()}
                                 for st in scene.history],
                        log=[{k: _jsonable(v) for k, v in row.items()} for row in log.rows])
            arrays["meta"] = np.array(json.dumps(meta))
            arrays["reference_x"], arrays["reference_cells"] = self.reference
            tmp = path.with_name(path.name + ".tmp")
            with tmp.open("wb") as f:
                np.savez(f, **arrays)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
            self.size = path.stat().st_size
        comm.barrier()
        self.count += 1
        self.seconds += time.perf_counter() - t0
        return path

    def summary(self) -> str:
        """One line on the cost of the checkpoints written."""
        if not self.count:
            return "checkpoints: none written"
        return (f"checkpoints: {self.count} written to {FILE}, {self.seconds:.2f} s in all "
                f"({self.seconds / self.count:.3f} s each), {self.size / 1024:.0f} KiB")


def _reference(msh):
    """Reference coordinates by input node and the input nodes of each original cell,
    gathered on rank 0 (None elsewhere); call before the mesh moves."""
    gi, x, n_nodes = _geometry(msh)
    orig, n_cells = _owned_cells(msh)
    cells = gi[msh.geometry.dofmaps[0][: orig.size]]
    X = _gather_rows(msh.comm, gi, x, n_nodes)
    C = _gather_rows(msh.comm, orig, cells, n_cells)
    return None if X is None else (X, C)


# ---------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------

def _read(path: Path, arrays: bool):
    """(metadata, {name: array} if ``arrays`` else None) of a checkpoint file;
    CheckpointError if it cannot be read whole (corrupt or truncated)."""
    try:
        with np.load(path) as data:
            meta = json.loads(str(data["meta"]))
            values = {k: data[k] for k in data.files if k != "meta"} if arrays else None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"{path} is corrupt or truncated ({type(err).__name__}: "
                              f"{err})") from None
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path} is corrupt: its metadata is not a table")
    missing = [k for k in META_KEYS if k not in meta]
    missing += [k for k in ARRAY_KEYS if values is not None and k not in values]
    if missing and meta.get("format") == FORMAT:
        raise CheckpointError(f"{path} is corrupt: it lacks {missing}")
    return meta, values


def read_meta(directory) -> dict:
    """The metadata of DIR/checkpoint.npz (scene, ranks, stepper, history, log)."""
    path = Path(directory) / FILE
    if not path.is_file():
        raise CheckpointError(f"no checkpoint in {directory} ({FILE} missing: the run "
                              "wrote none, or output.checkpoint_every = 0)")
    meta, _ = _read(path, arrays=False)
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"{path}: checkpoint format {meta.get('format')!r}, this "
                              f"version reads format {FORMAT}")
    return meta


FREE_SECTIONS = ("output",)   # may change on a restart: they do not change the solution


def check_scene(meta: dict, scene_dict: dict, directory) -> None:
    """Raise CheckpointError naming every key where ``scene_dict`` differs from the
    checkpoint's scene (the keys of FREE_SECTIONS may differ). A key the checkpoint lacks
    (a checkpoint written before the key existed) is accepted at its default value,
    which is what the code that wrote it used."""
    from .scene_file import defaults, kind_of

    stored = {s: k for s, k in meta["scene"].items() if s not in FREE_SECTIONS}
    given = {s: k for s, k in scene_dict.items() if s not in FREE_SECTIONS}
    default = defaults(kind_of(scene_dict))
    diffs = [f"{sec}.{key} = {given.get(sec, {}).get(key)!r} (checkpoint: {val!r})"
             for sec, keys in stored.items() for key, val in keys.items()
             if given.get(sec, {}).get(key) != val]
    diffs += [f"{sec}.{key} = {val!r} is not in the checkpoint"
              for sec, keys in given.items() for key, val in keys.items()
              if key not in stored.get(sec, {}) and val != default.get(sec, {}).get(key)]
    if diffs:
        raise CheckpointError(f"the scene to restart differs from the checkpoint in "
                              f"{directory}: " + "; ".join(diffs))


def load(directory, scene, scene_dict, stop: StopRequest | None = None, every=1):
    """Restore the freshly built ``scene`` (a `Soilbag`, before any increment) from
    DIR/checkpoint.npz (collective). Returns (StepperState, StepLog, Checkpointer) to
    pass to `Soilbag.run`. Raises CheckpointError if the scene or the mesh differ."""
    from .fem.stepping import StepLog
    from .scenes.soilbag import SoilbagState

    directory = Path(directory)
    meta = read_meta(directory)
    check_scene(meta, scene_dict, directory)
    msh = scene.problem.mesh
    orig, n_cells = _owned_cells(msh)
    gi, x, n_nodes = _geometry(msh)
    _, arrays = _read(directory / FILE, arrays=True)
    X, C = arrays["reference_x"], arrays["reference_cells"]
    cells = gi[msh.geometry.dofmaps[0][: orig.size]]
    same = (X.shape[0] == n_nodes and C.shape[0] == n_cells
            and np.array_equal(C[orig], cells) and np.array_equal(X[gi], x))
    if not msh.comm.allreduce(same, op=MPI.LAND):
        raise CheckpointError(
            f"the rebuilt mesh ({n_cells} cells, {n_nodes} nodes) is not the mesh of the "
            f"checkpoint in {directory} ({C.shape[0]} cells, {X.shape[0]} nodes, or the "
            "same counts with other coordinates or numbering: another gmsh version?)")
    for comp, obj in _components(scene).items():
        st = obj.state_arrays()
        prefix = f"points.{comp}."
        # every stored point field (the fresh scene lacks e.g. the last increment)
        points = {key[len(prefix):]: val[orig].reshape(-1, val.shape[-1])
                  for key, val in arrays.items() if key.startswith(prefix)}
        missing = [f"{prefix}{name}" for name in st.get("points", {}) if name not in points]
        if missing:
            raise CheckpointError(f"checkpoint in {directory} lacks {missing}")
        for name, f in st.get("functions", {}).items():
            key = f"functions.{comp}.{name}"
            if key not in arrays and name in st.get("optional_functions", ()):
                f.x.array[:] = 0.0       # written before the function existed
                continue
            if key not in arrays:
                raise CheckpointError(f"checkpoint in {directory} lacks {key}")
            V = f.function_space
            view = f.x.array.reshape(-1, V.dofmap.bs)
            view[V.dofmap.list[: orig.size]] = arrays[key][orig]
            f.x.scatter_forward()
        if (fp := st.get("facet_points")) is not None:
            _load_facet_points(arrays, comp, fp, directory)
        obj.load_state({"points": points, "scalars": meta["scalars"][comp]})
    msh.geometry.x[:] = arrays["geometry_x"][gi]
    scene.history[:] = [SoilbagState(**row) for row in meta["history"]]
    log = StepLog()
    log.rows = list(meta["log"])
    st = meta["stepper"]
    state = StepperState(**st)
    checkpointer = Checkpointer(scene, directory, scene_dict, every=every, stop=stop,
                                reference=(X, C))
    return state, log, checkpointer
