"""The calibration package's structure: what its cache key hashes, and how its modules import.

No simulation: the source walk runs on a temporary copy of the package's sources; the import
graph is read from the source text here too, independently of :mod:`key`'s reader.
"""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

from bearing_ros.analysis.calibration import key

PACKAGE = key.PACKAGE
CALIBRATION = PACKAGE / "analysis" / "calibration"


def unhashed(root: Path) -> str:
    """:func:`~key.source_hash` of the package under ``root``, without its cache (the tree
    changes between calls here)."""
    return key.source_hash.__wrapped__(key.CURVE_MODULES, root)


@pytest.fixture
def sources(tmp_path) -> Path:
    """A copy of the package's sources (byte code left behind), as a package root."""
    root = tmp_path / "bearing_ros"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    return root


def test_source_hash_is_stable_across_calls_and_copies(sources) -> None:
    first = unhashed(sources)
    assert unhashed(sources) == first
    assert key.source_hash() == first  # the copy holds the same files under the same names
    assert key.source_files(root=sources) == key.source_files()
    assert "physics/speed.py" in key.source_files()  # the integrator's: the old list left it out
    assert "analysis/estimator.py" not in key.source_files()  # reads curves, does not make them


def test_a_module_the_model_comes_to_import_changes_the_hash(sources) -> None:
    before = unhashed(sources)
    (sources / "physics" / "friction.py").write_text("MU = 0.1\n")
    assert unhashed(sources) == before  # nothing imports it: no curve can depend on it
    model = sources / "physics" / "model.py"
    model.write_text(model.read_text() + "\nfrom .friction import MU  # noqa\n")
    assert "physics/friction.py" in key.source_files(root=sources)
    assert unhashed(sources) != before


def test_a_changed_file_changes_the_hash(sources) -> None:
    before = unhashed(sources)
    path = sources / "analysis" / "calibration" / "bank.py"
    path.write_text(path.read_text() + "\n")
    assert unhashed(sources) != before


def test_byte_code_and_numba_caches_do_not_change_the_hash(sources) -> None:
    before = unhashed(sources)
    cache = sources / "physics" / "__pycache__"
    cache.mkdir()
    for name in ("kernels.integrate-1.py311.nbi", "kernels.integrate-1.py311.1.nbc",
                 "kernels.cpython-311.pyc", "stray.py"):
        (cache / name).write_bytes(b"\x00cache")
    assert unhashed(sources) == before


def test_a_missing_module_is_an_error(sources) -> None:
    with pytest.raises(FileNotFoundError, match="bearing_ros.analysis.nothing"):
        key.source_files(("bearing_ros.analysis.nothing",), sources)


# --- the import graph, from the source text ------------------------------------------------------

def module_file(name: str) -> Path | None:
    """The file of module ``bearing_ros.x.y`` (``x/y.py`` or ``x/y/__init__.py``), if any."""
    parts = name.split(".")[1:]
    base = PACKAGE.joinpath(*parts)
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """The ``bearing_ros`` modules ``path`` imports anywhere in it (functions included): ``from
    .x import name`` counts as module ``x``, or ``x.name`` where that is a module."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("bearing_ros")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            if not target.startswith("bearing_ros"):
                continue
            subs = {f"{target}.{a.name}" for a in node.names
                    if module_file(f"{target}.{a.name}") is not None}
            out |= subs if subs and len(subs) == len(node.names) else subs | {target}
    return out


def graph() -> dict[str, set[str]]:
    """Modules reachable from the calibration package and what each imports."""
    todo = [module_name(p) for p in CALIBRATION.glob("*.py")]
    out: dict[str, set[str]] = {}
    while todo:
        name = todo.pop()
        if name in out:
            continue
        path = module_file(name)
        assert path is not None, name
        out[name] = imports(path)
        todo += out[name]
    return out


def test_the_key_holds_every_module_the_package_imports() -> None:
    hashed = set(key.source_files())
    needed = {module_file(name).relative_to(PACKAGE).as_posix() for name in graph()}
    assert "physics/speed.py" in needed  # the integrator's, which the old list left out
    assert needed - hashed == set()


def test_the_package_imports_without_a_cycle_and_the_store_only_the_bank() -> None:
    edges = graph()
    state: dict[str, int] = {}  # 1: on the path, 2: done

    def visit(name: str, path: tuple[str, ...]) -> None:
        state[name] = 1
        for other in sorted(edges[name]):
            assert state.get(other) != 1, " -> ".join((*path, name, other))
            if other not in state:
                visit(other, (*path, name))
        state[name] = 2

    for name in sorted(edges):
        if name not in state:
            visit(name, ())
    prefix = "bearing_ros.analysis.calibration."
    assert {n for n in edges[prefix + "store"] if n.startswith(prefix)} == {prefix + "bank"}


def test_the_disk_cache_never_writes_through_a_link(tmp_path) -> None:
    """A link planted at a bank's name or its lock's (issue 25): the bank replaces the link,
    the lock is not taken through it, neither target is touched."""
    import numpy as np

    from bearing_ros.analysis.calibration.bank import Bank
    from bearing_ros.analysis.calibration.settings import CLEARANCE_INDICATORS
    from bearing_ros.analysis.calibration.store import DiskStore

    k = len(CLEARANCE_INDICATORS)
    curve = Bank.from_windows("normal", [0.0, 20.0, 40.0],
                              np.random.default_rng(1).normal(size=(2, 3, 2, k)))
    store = DiskStore(tmp_path / "cache")
    victim, lock_victim = tmp_path / "victim.npz", tmp_path / "lock-victim"
    victim.write_text("a user's file")
    store.path("k").parent.mkdir(parents=True)
    store.path("k").symlink_to(victim)
    store.path("k").with_suffix(".lock").symlink_to(lock_victim)
    with store.lock("k"):
        store.put("k", curve)
    assert victim.read_text() == "a user's file" and not lock_victim.exists()
    assert not store.path("k").is_symlink()
    assert Bank.load(store.path("k")).condition == "normal"
