"""The MJCF models are found from a built wheel as well as from the checkout."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(out),
         str(REPO)],
        capture_output=True, text=True,
    )
    if proc.returncode != 0:
        pytest.fail(f"wheel build failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    (path,) = out.glob("robolearn-*.whl")
    return path


def test_wheel_carries_the_models(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert "robolearn/models/spinbot.xml" in names
    assert "robolearn/assets.py" in names


def test_models_found_from_an_installed_wheel(wheel, tmp_path):
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)  # a wheel is installed by unpacking it
    code = (
        "import robolearn.assets as a, mujoco; p = a.model_path('spinbot'); "
        "assert 'site' in str(p) and p.parent.name == 'models' and p.parent.parent.name == "
        "'robolearn', p; mujoco.MjModel.from_xml_path(str(p)); print(p)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"}, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert str(target) in proc.stdout


def test_wheel_carries_the_course_recording(wheel, tmp_path):
    names = zipfile.ZipFile(wheel).namelist()
    assert "robolearn/data/spinbotdata.txt" in names
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    code = ("from robolearn.spinbot import course_dataset, course_data_path; d = course_dataset(); "
            "assert d.n_samples == 100 and d.rate == 500.0; print(course_data_path())")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"}, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert str(target) in proc.stdout


def test_nothing_in_the_product_refers_to_shared():
    for folder in ("robolearn", "experiments", "notebooks", "benchmarks"):
        for path in (REPO / folder).rglob("*.py"):
            assert "shared/data" not in path.read_text(), path


def test_wheel_is_typed_and_has_one_version(wheel):
    import robolearn

    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        (meta,) = [n for n in names if n.endswith(".dist-info/METADATA")]
        metadata = zf.read(meta).decode()
    assert "robolearn/py.typed" in names  # PEP 561: type checkers read the annotations
    assert f"\nVersion: {robolearn.__version__}\n" in metadata  # read from robolearn/__init__.py
    assert wheel.name.startswith(f"robolearn-{robolearn.__version__}-")
    for version in ("3.11", "3.12", "3.13"):
        assert f"Classifier: Programming Language :: Python :: {version}\n" in metadata
    assert "Author-email: robolearn maintainers" in metadata
    # no invented addresses: the project states URLs once it has a public home
    assert "Project-URL:" not in metadata
    # dm-control only through the extra: the core installs from wheels on 3.13 as well
    requires = [line for line in metadata.splitlines() if line.startswith("Requires-Dist: dm-control")]
    assert requires and all("extra ==" in line for line in requires), requires


def test_without_dm_control_the_import_names_what_to_install():
    code = ("import sys; sys.modules['dm_control'] = None\n"
            "try:\n    import robolearn.throw.dmc\n"
            "except ModuleNotFoundError as exc:\n    print(exc.name, exc)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=REPO)
    assert out.stdout.startswith("dm_control robolearn.throw.dmc needs dm_control")
    assert "pip install 'robolearn[dmc]'" in out.stdout and "3.13" in out.stdout


def _index_reachable() -> str | None:
    """``None`` when pip's package index answers, else why not."""
    import os
    import urllib.request

    url = os.environ.get("PIP_INDEX_URL", "https://pypi.org/simple/")
    try:
        with urllib.request.urlopen(url.rstrip("/") + "/pip/", timeout=15):
            return None
    except OSError as exc:
        return f"the package index {url} is unreachable ({exc})"


def test_the_core_installs_from_wheels_on_every_supported_python(tmp_path):
    """pip's resolver finds a wheel of every core dependency for Python 3.11, 3.12 and 3.13
    (this machine runs one of them; ``--python-version`` asks for the others' wheels)."""
    why = _index_reachable()
    if why:
        pytest.skip(why)
    procs = {version: subprocess.Popen(
        [sys.executable, "-m", "pip", "install", "--dry-run", "--only-binary=:all:",
         "--python-version", version, "--target", str(tmp_path / version),
         "--report", str(tmp_path / f"{version}.json"), "--quiet", str(REPO)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for version in ("3.11", "3.12", "3.13")}
    import json

    for version, proc in procs.items():
        out, _ = proc.communicate(timeout=600)
        errors = "\n".join(line for line in out.splitlines() if not line.startswith("WARNING"))
        if proc.returncode != 0 and any(word in out for word in (
                "NewConnectionError", "Max retries exceeded", "Temporary failure in name resolution")):
            pytest.skip(f"the package index dropped out: {errors[-300:]}")
        assert proc.returncode == 0, f"Python {version}:\n{errors[-3000:]}"
        report = json.loads((tmp_path / f"{version}.json").read_text())
        names = {item["metadata"]["name"].lower() for item in report["install"]}
        assert {"robolearn", "mujoco", "pin", "numpy", "scipy", "scikit-learn", "cvxpy"} <= names
        assert all(item["download_info"]["url"].endswith(".whl") for item in report["install"]
                   if item["metadata"]["name"] != "robolearn")


def test_the_readme_states_the_supported_pythons():
    import tomllib

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    readme = (REPO / "README.md").read_text()
    line = readme[readme.index("## Install"):readme.index("```bash")]
    assert project["requires-python"] == ">=3.11"
    versions = [c.rpartition(":: ")[2] for c in project["classifiers"]
                if c.startswith("Programming Language :: Python :: 3.")]
    assert versions == ["3.11", "3.12", "3.13"]
    assert "Python 3.11, 3.12 or 3.13" in line and "`.[dmc]`" in line
    assert "dmc" in project["optional-dependencies"]
    assert not any(d.startswith("dm-control") for d in project["dependencies"])


def test_the_project_environment_gets_dm_control_only_where_it_has_wheels():
    """make's environment installs the test extra, which carries dm-control below Python 3.13
    (the dm_control tests run there); naming the extra [dmc] would build labmaze on 3.13."""
    import re
    import tomllib

    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert "dm-control>=1.0.30; python_version < '3.13'" in extras["test"]
    installs = re.findall(r"pip install --quiet -e '\.\[([a-z,]+)\]'", (REPO / "Makefile").read_text())
    (line,) = [extras for extras in installs if "test" in extras.split(",")]
    assert "dmc" not in line.split(",")
