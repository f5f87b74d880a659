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
