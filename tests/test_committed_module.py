"""The committed paparazzi_module/ is exactly the rendering of params/bebop1.toml."""
from pathlib import Path

from codegen.render import render
from codegen.schema import load_params

ROOT = Path(__file__).resolve().parent.parent
COMMITTED = ROOT / "paparazzi_module"


def _files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_committed_module_is_the_bebop1_rendering(tmp_path):
    render(load_params("bebop1"), tmp_path)
    fresh, committed = _files(tmp_path), _files(COMMITTED)
    assert sorted(fresh) == sorted(committed), "run `make paparazzi-module` and commit the result"
    for name in fresh:
        assert fresh[name] == committed[name], f"{name} differs: run `make paparazzi-module` and commit"


def test_rendering_twice_gives_identical_bytes(tmp_path):
    render(load_params("bebop1"), tmp_path / "a")
    render(load_params("bebop1"), tmp_path / "b")
    assert _files(tmp_path / "a") == _files(tmp_path / "b")
