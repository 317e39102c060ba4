#!/usr/bin/env python3
"""Summarises the GoogleTest JSON reports that each ctest suite process writes (tools/test.sh).

ctest sees one result per suite (tools/cmake/gtest_suites.cmake); these reports keep the figures
per test: how many ran, failed and were skipped, and which were slowest.
Usage: test_results.py RESULTS_DIR [SLOWEST] [CTEST_LOG]
With CTEST_LOG, every GoogleTest suite that ctest started and that wrote no report (a crash or a
timeout ends a suite before GoogleTest writes it) is named.
"""
import json
import pathlib
import re
import sys


def main():
    folder = pathlib.Path(sys.argv[1])
    slowest = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    ctest_log = pathlib.Path(sys.argv[3]) if len(sys.argv) > 3 else None
    tests, unreadable = [], []
    for path in sorted(folder.glob("*.json")):
        try:
            report = json.loads(path.read_text())
        except (OSError, ValueError):
            unreadable.append(path.name)  # a suite killed mid-write (timeout, crash)
            continue
        binary = path.stem.split(".", 1)[0]
        for suite in report.get("testsuites", []):
            for test in suite.get("testsuite", []):
                seconds = float(str(test.get("time", "0s")).rstrip("s") or 0)
                failed = bool(test.get("failures"))
                # SKIPPED: GTEST_SKIP; SUPPRESSED / NOTRUN: a DISABLED_ test.
                skipped = test.get("result") in ("SKIPPED", "SUPPRESSED") or test.get("status") == "NOTRUN"
                tests.append((seconds, f"{binary}.{suite['name']}.{test['name']}", failed, skipped))
    failed = [name for _, name, f, _ in tests if f]
    skipped = [name for _, name, _, s in tests if s]
    print(f"smarl test: {len(tests)} GoogleTest tests in {len(list(folder.glob('*.json')))} suite "
          f"processes: {len(tests) - len(failed) - len(skipped)} passed, {len(failed)} failed, "
          f"{len(skipped)} skipped")
    for name in skipped:
        print(f"  skipped: {name}")
    for name in failed:
        print(f"  FAILED:  {name}")
    for name in unreadable:
        print(f"  no complete report (killed?): {name}")
    if ctest_log is not None and ctest_log.exists():
        reports = {path.stem for path in folder.glob("*.json")}
        started = re.findall(r"Start +\d+: (smarl_\w+_tests\.\S+)", ctest_log.read_text(errors="replace"))
        for name in sorted(set(started)):
            if name.replace("/", "_") not in reports:
                print(f"  no report (crashed or timed out?): {name}")
    print(f"smarl test: the {slowest} slowest GoogleTest tests (a suite's limit: the TIMEOUT in "
          "tests/CMakeLists.txt)")
    for seconds, name, _, _ in sorted(tests, reverse=True)[:slowest]:
        print(f"  {seconds:8.2f} s  {name}")


if __name__ == "__main__":
    main()
