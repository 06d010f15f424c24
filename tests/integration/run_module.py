# SPDX-License-Identifier: MIT
"""Runs one integration test module (ctest calls this). A skipped test is listed at the end; with
HIL_NO_SKIP=1 (scripts/test.sh sets it: its setup installs everything the tests need and CI runs
as root) a skip fails the module, so a check that silently did not run cannot pass as green."""
import os
import sys
import unittest


def main():
    module = sys.argv[1]
    sys.path.insert(0, os.getcwd())
    suite = unittest.defaultTestLoader.loadTestsFromName(module)
    result = unittest.TextTestRunner(verbosity=2).run(suite)
    for test, reason in result.skipped:
        print(f"SKIPPED {test.id()}: {reason}")
    if not result.wasSuccessful():
        return 1
    if result.skipped and os.environ.get("HIL_NO_SKIP") == "1":
        print(f"{len(result.skipped)} test(s) skipped with HIL_NO_SKIP=1: each must run here", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
