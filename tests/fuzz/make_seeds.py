"""Seed corpora of the fuzz harnesses: the bad-input corpus's files (tests/corpus) and valid
files, sorted by harness, written under OUT_DIR/<harness>/, and the inputs in
regressions/<harness>/ that once made a harness fail.

    python3 tests/fuzz/make_seeds.py OUT_DIR

The landmark harness reads the first byte as the extension's index (.json, .ljson, .npy,
.csv, .txt), the template harness a template JSON: small_template/small_head.json (every
field, on a 15-vertex mesh the harness puts beside it) and the corpus's small cases. The
corpus's edited copies of the generic head's JSON (130 KB) are left out: the harnesses read
at most 64 KiB (fuzz.sh's -max_len), and every copy cut there is the same malformed prefix."""

import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "corpus"))
import make_corpus  # noqa: E402

LANDMARK_EXTENSIONS = (".json", ".ljson", ".npy", ".csv", ".txt")
MESH_FORMATS = ("ply", "obj", "stl", "off", "xyz")


def write(folder, name, data):
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data)


def main(out_dir):
    corpus = tempfile.mkdtemp(prefix="head_recon_seeds_")
    make_corpus.make_cases(corpus)
    counts = {}
    for root, _, files in os.walk(corpus):
        for name in files:
            path = os.path.join(root, name)
            with open(path, "rb") as f:
                data = f.read()
            ext = os.path.splitext(name)[1].lower()
            if name == "generic_head.json":
                harness, seed = "template", data
            elif ext[1:] in MESH_FORMATS:
                harness, seed = ext[1:], data
            elif ext in LANDMARK_EXTENSIONS and name != "cases.json" and name.startswith(("lm", "pairs")):
                harness, seed = "landmarks", bytes([LANDMARK_EXTENSIONS.index(ext)]) + data
            else:
                continue
            if len(seed) > (65536 if harness == "template" else 200000):
                continue
            rel = os.path.relpath(path, corpus).replace(os.sep, "_")
            write(os.path.join(out_dir, harness), rel, seed)
            counts[harness] = counts.get(harness, 0) + 1
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "small_template", "small_head.json"), "rb") as f:
        write(os.path.join(out_dir, "template"), "small_head.json", f.read())
    # Inputs that once made a harness fail (regressions/<harness>/), kept as seeds.
    regressions = os.path.join(here, "regressions")
    for harness in sorted(os.listdir(regressions)) if os.path.isdir(regressions) else []:
        for name in sorted(os.listdir(os.path.join(regressions, harness))):
            with open(os.path.join(regressions, harness, name), "rb") as f:
                write(os.path.join(out_dir, harness), "regression_" + name, f.read())
            counts[harness] = counts.get(harness, 0) + 1
    shutil.rmtree(corpus)
    for harness in sorted(counts):
        print("%-10s %d seeds" % (harness, counts[harness]))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "fuzz_seeds")
