"""Runs the bad-input corpus (make_corpus.py) and checks every case's outcome.

    python3 tests/corpus/run_corpus.py --cli build/head-recon [--module addon/head_recon] [-k WORD]

--cli runs each case's command line; --module imports the native module from that folder
and runs each case's `module` call (a Python module of another interpreter than this one
cannot be imported: run this script with the Python the module was built for, or from
Blender, tests/blender/test_corpus.py). Prints one line per failing case and a table per
category: cases, crashes (a signal or an exit code other than 0 and 2), hangs (over the time
limit), unclear messages (not one line, no file name, or not the expected fragment), silent
garbage (exit 0 where an error was due) and refusals of good input. Exits 1 if any case
fails.
"""

import argparse
import collections
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_corpus  # noqa: E402

KINDS = ("crash", "hang", "unclear", "garbage", "refused")


def expand(value, folder):
    return value.replace("{dir}", folder).replace("{template}", make_corpus.TEMPLATE_DIR)


def judge(case, code, text, folder):
    """None when the outcome is the expected one, else (kind, why)."""
    if code is None:
        return "hang", "no answer within the time limit"
    if code not in (0, 2):
        return "crash", "exit code %s" % code
    if case["code"] == 2 and code == 0:
        return "garbage", "accepted"
    if case["code"] == 0 and code != 0:
        return "refused", text.strip()
    if case["code"] == 2:
        lines = text.strip().splitlines()
        if len(lines) != 1:
            return "unclear", "%d lines: %r" % (len(lines), text[:300])
        if any(ord(c) < 0x20 or ord(c) == 0x7f for c in lines[0]):
            return "unclear", "raw bytes: %r" % lines[0][:300]
        names = expand(case["names"], folder)
        if names and names not in lines[0]:
            return "unclear", "does not name %s: %s" % (names, lines[0])
    fragment = expand(case["message"], folder)
    if fragment and fragment not in text:
        return "unclear", "expected %r in: %s" % (fragment, text.strip()[:400])
    return None


def run_cli(cli, case, folder, timeout):
    argv = [cli] + [expand(a, folder) for a in case["cli"]]
    try:
        result = subprocess.run(argv, capture_output=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, ""
    code = result.returncode if result.returncode >= 0 else 128 - result.returncode
    text = (result.stderr if code != 0 else result.stdout).decode("utf-8", "backslashreplace")
    return code, text


def run_module(native, template, case, folder):
    """(code, message) of the case's module call: 0 and "" when it returns, 2 and the
    message for InvalidInput (a ValueError), 1 for any other exception."""
    function, path = case["module"][0], expand(case["module"][1], folder)
    try:
        if function == "load_mesh":
            native.load_mesh(path)
        elif function == "surface":
            mesh = native.load_mesh(path)
            native.ScanSurface(mesh.V, mesh.F)
        elif function == "load_template":
            native.load_template(path)
        elif function == "load_landmarks":
            native.load_landmarks(path, template)
        elif function == "check_landmarks":
            native.check_landmark_layout(native.load_landmarks(path, template), template)
        else:
            raise AssertionError("unknown module call " + function)
    except native.InvalidInput as e:
        return 2, str(e)
    except Exception as e:  # noqa: BLE001 - every other exception is a failure of the case
        return 1, "%s: %s" % (type(e).__name__, e)
    return 0, ""


def module_judge(case, code, text, folder):
    """As judge, for a module call: the fragment is checked only for errors (a module call
    prints nothing), and only the fragments about the files the call reads."""
    if case["code"] == 0:
        return None if code == 0 else ("refused", text)
    if code == 0:
        # A command-line precondition the call does not reach (an option, the fit's scan).
        return None if case["category"] in ("options", "output") else ("garbage", "accepted")
    if code != 2:
        return "crash", text
    if "\n" in text.strip():
        return "unclear", text
    if any(ord(c) < 0x20 or ord(c) == 0x7f for c in text):
        return "unclear", "raw bytes: %r" % text[:300]
    names = expand(case["names"], folder)
    # ScanSurface is given arrays, not a file: its message cannot name one.
    if names and names not in text and case["module"][0] != "surface":
        return "unclear", "does not name %s: %s" % (names, text)
    return None


def run(cli=None, native=None, keyword="", timeout=120.0, quiet=False, categories=None, show=False):
    """Runs the cases; returns {category: Counter of outcomes} and the list of failures."""
    folder = tempfile.mkdtemp(prefix="head_recon_corpus_")
    cases = make_corpus.make_cases(folder)
    template = native.load_template(make_corpus.TEMPLATE_DIR) if native else None
    table = collections.OrderedDict()
    failures = []
    for case in cases:
        if keyword and keyword not in case["category"] + "/" + case["name"]:
            continue
        if categories and case["category"] not in categories:
            continue
        counts = table.setdefault(case["category"], collections.Counter())
        counts["cases"] += 1
        verdicts = []
        if cli and case["cli"]:
            code, text = run_cli(cli, case, folder, timeout)
            if show:
                print("%s/%s: %s %s" % (case["category"], case["name"], code, text.strip().splitlines()[:1]))
            verdicts.append(("cli", judge(case, code, text, folder)))
        if native and case["module"]:
            code, text = run_module(native, template, case, folder)
            verdicts.append(("module", module_judge(case, code, text, folder)))
        for where, verdict in verdicts:
            if verdict:
                kind, why = verdict
                counts[kind] += 1
                failures.append("%s/%s (%s): %s: %s" % (case["category"], case["name"], where, kind, why))
    if not quiet:
        for line in failures:
            print("FAIL " + line)
        print("%-10s %6s %s" % ("category", "cases", " ".join("%8s" % k for k in KINDS)))
        total = collections.Counter()
        for category, counts in table.items():
            total.update(counts)
            print("%-10s %6d %s" % (category, counts["cases"], " ".join("%8d" % counts[k] for k in KINDS)))
        print("%-10s %6d %s" % ("total", total["cases"], " ".join("%8d" % total[k] for k in KINDS)))
    return table, failures


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cli", help="the head-recon executable")
    parser.add_argument("--module", help="the folder holding the _native module (addon/head_recon)")
    parser.add_argument("-k", default="", help="only cases whose category/name holds this")
    parser.add_argument("--show", action="store_true", help="print every case's message")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds a CLI case may take")
    args = parser.parse_args()
    native = None
    if args.module:
        sys.path.insert(0, os.path.abspath(args.module))
        import _native as native  # noqa: E402
    if not args.cli and not native:
        parser.error("give --cli, --module or both")
    _, failures = run(args.cli, native, args.k, args.timeout, show=args.show)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
