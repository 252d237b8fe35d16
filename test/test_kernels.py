"""The compiled kernels' data layout (:mod:`bearing_ros.physics.kernels.params`) and their
warm-up (:mod:`bearing_ros.physics.warm`)."""

from __future__ import annotations

import ast
import inspect
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from bearing_ros.physics.kernels import params
from bearing_ros.physics.model import CONDITIONS, Operating, Structure, make_model

MODELS = [make_model(operating=Operating(condition=condition, defect_profile=profile),
                     structure=Structure(paper_housing=paper))
          for condition in CONDITIONS for profile in ("step", "geometric")
          for paper in (False, True)]


def _slots(prefix: str) -> dict[str, int]:
    """The layout constants of ``params`` named ``prefix``..., name -> index."""
    return {name: value for name, value in vars(params).items()
            if name.startswith(prefix) and type(value) is int}


@pytest.mark.parametrize("prefix, count", [("P_", params.N_PARAMS), ("F_", params.N_FSTATE),
                                           ("I_", params.N_ISTATE), ("R_", params.N_RHS)])
def test_layout_names_are_unique_and_cover_every_slot(prefix, count) -> None:
    assert sorted(_slots(prefix).values()) == list(range(count))


def test_parameters_writes_every_slot_once_by_name() -> None:
    """The builder's source writes ``p[P_X]`` once for every ``P_*`` name and nothing else."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(params.parameters)))
    writes = [node for node in ast.walk(tree) if isinstance(node, ast.Subscript)
              and isinstance(node.ctx, ast.Store)]
    assert all(isinstance(w.value, ast.Name) and w.value.id == "p" for w in writes)
    assert all(isinstance(w.slice, ast.Name) for w in writes)  # by name, no positional index
    assert sorted(w.slice.id for w in writes) == sorted(_slots("P_"))


@pytest.mark.parametrize("model", MODELS, ids=lambda m: "-".join(
    [m.operating.condition, m.operating.defect_profile,
     "paper" if m.structure.paper_housing else "reaction"]))
def test_parameters_fill_every_slot_with_its_quantity(model) -> None:
    step = 1 / 76800
    p = params.parameters(model, step)
    assert p.shape == (params.N_PARAMS,) and np.isfinite(p).all()
    assert p[params.P_H] == step
    assert p[params.P_HALF_CLEARANCE] == model.clearance / 2
    assert p[params.P_LOAD] == model.load
    assert p[params.P_INV_MR] == 1 / model.masses[2]
    assert p[params.P_REACTION] == (0.0 if model.structure.paper_housing else 1.0)
    assert p[params.P_DEPTH] == model.defect_depth
    assert p[params.P_GEOMETRIC] == float(model.geometric)
    assert (p[params.P_FLOOR] == -1.0) == (not model.geometric)
    assert p[params.P_PERIOD] == pytest.approx(
        np.pi if model.defect_ball >= 0 else 2 * np.pi / model.n_balls)
    for speed, ratio in ((params.P_OMEGA_CAGE, params.P_CAGE_RATIO),
                         (params.P_OMEGA_REL, params.P_REL_RATIO),
                         (params.P_SLIP_CAGE, params.P_SLIP_RATIO)):
        assert p[speed] == pytest.approx(p[ratio] * model.omega_shaft, rel=1e-12)


def test_rhs_scalars_entries_are_the_parameters_of_their_names() -> None:
    rhs = params.rhs_scalars(np.arange(params.N_PARAMS, dtype=float))
    assert len(rhs) == params.N_RHS
    for name, index in _slots("R_").items():
        assert rhs[index] == getattr(params, "P_" + name[2:]), name


WORKLOAD = """
import json, sys
from numba.core.dispatcher import Dispatcher
from bearing_ros.physics.batch import simulate_batch
from bearing_ros.physics.integrator import StreamingSimulator, simulate
from bearing_ros.physics.model import CONDITIONS, Operating, make_model
from bearing_ros.physics.speed import SpeedProfile
from bearing_ros.physics.warm import every_source

models = [make_model(operating=Operating(condition=c, defect_profile=f))
          for c in CONDITIONS for f in ("step", "geometric")]
simulate_batch(models, 0.005)
simulate_batch(models, 0.005, cage_slip=0.01, seed=1)
for m in models:
    simulate(m, 0.005, defect_growth_mm_per_h=100.0)
    ramp = StreamingSimulator(m, cage_slip=0.01, seed=2,
                              rpm_profile=SpeedProfile.parse("0:1200,0.005:1500"))
    for _ in range(3):
        ramp.next(128)
    ramp.set_operating(Operating(condition="outer", rpm=1800.0), rpm_ramp_s=0.002)
    ramp.next(128)
    simulate(m, 0.005, realism=every_source(), seed=3)
    simulate(m, 0.005, realism=every_source(), seed=3,
             rpm_profile=SpeedProfile.parse("0:1200,0.005:1500"))
missed = sorted(f"{name}.{key}" for name, module in sys.modules.items()
                if name.startswith("bearing_ros.") for key, obj in vars(module).items()
                if isinstance(obj, Dispatcher) and obj.__module__ == name
                and sum(obj.stats.cache_misses.values()))
print(json.dumps(missed))
"""


@pytest.mark.slow
def test_warm_up_covers_every_kernel_a_simulation_calls(tmp_path) -> None:
    """After :func:`~bearing_ros.physics.warm.exercise` has filled a fresh numba cache, a process
    running every kind of simulation loads every compiled function from it (none compiled
    afresh, whose code may round differently: see the warm module)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    warm = subprocess.run([sys.executable, "-c",
                           "from bearing_ros.physics.warm import exercise; exercise()"],
                          env=env, capture_output=True, text=True)
    assert warm.returncode == 0, warm.stderr[-2000:]
    done = subprocess.run([sys.executable, "-c", WORKLOAD], env=env, capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout.strip().splitlines()[-1]) == []


def test_the_paper_rig_parts_leave_the_rig_variant_out_and_unknown_parts_are_refused() -> None:
    """The demo, the calibration and the datasets compile what a simulation without a rig's
    realism runs; the test session asks for every part."""
    from bearing_ros.physics import warm

    assert warm.PAPER_RIG == ("lockstep", "lone") and set(warm.PAPER_RIG) < set(warm.PARTS)
    with pytest.raises(ValueError, match="parts must be of"):
        warm.kernel_processes(("lockstep", "gpu"))
    with pytest.raises(ValueError, match="part must be one of"):
        warm.exercise("gpu")


def test_a_stamped_cache_starts_no_children_until_a_file_changes(tmp_path, monkeypatch) -> None:
    """cache_kernels starts its children (here a stand-in that exits at once) until a stamp says
    the cache held the parts; then none, in any process, until one of numba's cache files or a
    source file changes; with no disk cache, every time."""
    from bearing_ros.physics import warm

    started = []

    def children(parts):
        started.append(parts)
        return [subprocess.Popen([sys.executable, "-c", "pass"], stderr=subprocess.PIPE,
                                 text=True)]

    def call(parts):  # as a new process would: cache_kernels remembers its calls in a process
        warm.cache_kernels.cache_clear()
        warm.cache_kernels(parts)

    monkeypatch.setattr(warm, "kernel_processes", children)
    monkeypatch.setenv("BEARING_ROS_CACHE", str(tmp_path / "cache"))
    state = warm._cache_state()
    assert state["cache"] and state["sources"]  # the session compiled the kernels (conftest)
    call(("lone",))
    call(("lone",))
    call(("lockstep",))  # another part: its own stamp
    assert started == [("lone",), ("lockstep",)]
    stamps = sorted((tmp_path / "cache" / "kernels").glob("warm-lone-*.json"))
    assert len(stamps) == 1 and json.loads(stamps[0].read_text()) == state
    assert stamps[0] == warm._stamp_path(("lone",))
    with monkeypatch.context() as clone:  # another checkout of the package: its own stamp
        clone.setattr(warm, "PACKAGE", tmp_path / "clone" / "bearing_ros")
        assert warm._stamp_path(("lone",)) != stamps[0]
    one = sorted(state["cache"])[0]
    stat = os.stat(one)
    os.utime(one, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    try:
        call(("lone",))  # a cache file rewritten: the children again
    finally:
        os.utime(one, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    assert started[-1] == ("lone",) and len(started) == 3
    monkeypatch.setenv("BEARING_ROS_CACHE", "")
    call(("lone",))
    call(("lone",))
    warm.cache_kernels.cache_clear()
    assert len(started) == 5


def test_sources_digest_follows_every_module(tmp_path) -> None:
    from bearing_ros.physics.kernels.cache import PACKAGE_DIR, sources_digest

    for path in PACKAGE_DIR.glob("*.py"):
        (tmp_path / path.name).write_bytes(path.read_bytes())
    before = sources_digest(tmp_path)
    assert before == sources_digest()
    (tmp_path / "contact.py").write_text((tmp_path / "contact.py").read_text() + "\n")
    assert sources_digest(tmp_path) != before


DROP = """
import sys
sys.meta_path[:] = [f for f in sys.meta_path  # the copy's modules, not the installed tree's
                    if not getattr(f, '__module__', '').startswith('__editable__')]
import numpy as np
from bearing_ros.physics.kernels import params, spall
assert params.__file__.startswith(sys.argv[1]), params.__file__
print(spall.spall_drop(0.0, np.arange(params.N_PARAMS, dtype=float) + 0.5))
"""


def test_a_kernel_follows_a_change_in_another_module(tmp_path) -> None:
    """spall.py's cached ``spall_drop`` reads ``p[P_DEPTH]``: moving that slot in params.py alone
    (spall.py untouched) must not leave the cached code reading the old slot."""
    import shutil

    from bearing_ros.physics.kernels.cache import PACKAGE_DIR

    tree = tmp_path / "tree"
    shutil.copytree(PACKAGE_DIR.parents[1], tree / "bearing_ros",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"), PYTHONPATH=str(tree))

    def drop() -> float:
        done = subprocess.run([sys.executable, "-c", DROP, str(tree)], env=env,
                              capture_output=True, text=True, cwd=tmp_path)
        assert done.returncode == 0, done.stderr[-2000:]
        return float(done.stdout.split()[-1])

    assert drop() == params.P_DEPTH + 0.5  # compiled, and cached
    assert drop() == params.P_DEPTH + 0.5  # loaded
    source = tree / "bearing_ros" / "physics" / "kernels" / "params.py"
    text = source.read_text()
    moved = text.replace(f"P_DEPTH = {params.P_DEPTH}\n", f"P_DEPTH = {params.P_KH}\n", 1)
    moved = moved.replace(f"P_KH = {params.P_KH}\n", f"P_KH = {params.P_DEPTH}\n", 1)
    assert moved != text
    source.write_text(moved)
    assert drop() == params.P_KH + 0.5
