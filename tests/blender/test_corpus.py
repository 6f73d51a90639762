"""The bad-input corpus (tests/corpus) through the native module as Blender loads it, and a
subset of it through the headless command (scripts/fit_blend.py): the exit code and one
error line naming the file."""

import os
import subprocess
import sys

import bpy
import pytest

from conftest import REPO

sys.path.insert(0, os.path.join(REPO, "tests", "corpus"))
import make_corpus  # noqa: E402
import run_corpus  # noqa: E402

SCRIPT = os.path.join(REPO, "scripts", "fit_blend.py")

# Cases whose file is given to the headless command as the scan (mesh readers and the fit's
# scan checks) or as the landmarks.
HEADLESS_SCANS = ("ply/count-2^63-no-props-little", "ply/binary-fewer-faces-declared", "ply/huge-coordinate",
                  "obj/uppercase-V", "obj/binary-garbage", "stl/binary-nan", "off/huge-vertex-count",
                  "fit/scan-one-point", "fit/scan-collinear")
HEADLESS_LANDMARKS = ("landmarks/mirrored-ibug68", "landmarks/left-right-names-swapped",
                      "landmarks/nasion-1um-from-nose-tip", "landmarks/folder-json", "landmarks/json-raw-bytes")


def test_every_module_case_gives_its_outcome():
    from head_recon import _native

    table, failures = run_corpus.run(native=_native, quiet=True)
    assert sum(counts["cases"] for counts in table.values()) >= 150
    assert not failures, "\n".join(failures)


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    folder = str(tmp_path_factory.mktemp("corpus"))
    return folder, {c["category"] + "/" + c["name"]: c for c in make_corpus.make_cases(folder)}


def headless(*args):
    binary = bpy.app.binary_path
    if binary and os.path.basename(binary).startswith("blender"):
        command = [binary, "-b", "--factory-startup", "-P", SCRIPT, "--", *args]
    else:
        command = [sys.executable, SCRIPT, "--", *args]
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    return subprocess.run(command, capture_output=True, text=True, timeout=300, env=environment)


def file_of(case, folder):
    """The hostile file of a case: the path its error must name."""
    return run_corpus.expand(case["names"], folder)


@pytest.mark.parametrize("key", HEADLESS_SCANS + HEADLESS_LANDMARKS)
def test_headless_command_refuses_with_one_line(corpus, key):
    folder, cases = corpus
    case = cases[key]
    bad = file_of(case, folder)
    out = os.path.join(folder, "out_" + key.replace("/", "_") + ".blend")
    if key in HEADLESS_SCANS:
        result = headless("--scan", bad, "--landmarks", os.path.join(folder, "lm_good.json"), "--out", out)
    else:
        result = headless("--scan", make_corpus.TEMPLATE_OBJ, "--landmarks", bad, "--out", out)
    errors = [line for line in result.stderr.splitlines() if line.startswith("fit_blend: error:")]
    assert result.returncode == 2, result.stdout[-2000:] + result.stderr[-2000:]
    assert len(errors) == 1, result.stderr
    assert os.path.basename(bad) in errors[0], errors[0]
    assert not os.path.exists(out)
