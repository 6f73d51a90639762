"""Fixtures shared by the detector's tests: the native module and the embedded sample
(samples/make_sample.py, made once per session)."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "addon"))

from head_recon.core import native as native_loader  # noqa: E402


@pytest.fixture(scope="session")
def nat():
    return native_loader.module()


@pytest.fixture(scope="session")
def sample(tmp_path_factory):
    out = tmp_path_factory.mktemp("sample")
    subprocess.run([sys.executable, os.path.join(ROOT, "samples", "make_sample.py"), str(out)], check=True,
                   capture_output=True)
    truth = json.load(open(out / "face_landmarks.json"))["points"]
    return out, {n: np.array(p) for n, p in truth.items()}
