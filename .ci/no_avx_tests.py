"""Runs the numerical test binaries on an emulated x86-64 CPU without AVX or FMA (SSE2 only).

faer (through pulp) picks its kernels from the CPU it finds, so `RCSA_ISA` cannot lower them;
qemu's user-mode emulator with `-cpu qemu64` presents a baseline x86-64 CPU to the unchanged
test binaries, so faer and rcsa both run their SSE2 paths. Emulation is about 25 times slower
than the host, so this runs the numerical suites that finish in minutes there (rcsa-core's
kernels and coupling, the property tests against direct FE assembly, the FE reference: about
three minutes on two cores) and not the CLI's, whose tests start the binary natively.

Reads the `cargo test --no-run --message-format=json` lines on standard input (the binaries
the main test run built, so nothing is rebuilt), runs the chosen ones and exits non-zero if
any fails.
"""

import json
import os
import subprocess
import sys
import time

# (package, test target): the library's unit tests and the numerical integration suites.
CHOSEN = {
    ("rcsa-core", "rcsa_core"),
    ("rcsa-core", "lane_pipeline"),
    ("rcsa-core", "coupling_cases"),
    ("rcsa-core", "reference_oracle"),
    ("rcsa", "hand_cases"),
    ("rcsa", "properties"),
    ("rcsa-fe", "fe_reference"),
}


def main() -> int:
    runs = []
    for line in sys.stdin:
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            continue
        if msg.get("reason") != "compiler-artifact" or not msg.get("executable"):
            continue
        if not msg.get("profile", {}).get("test"):
            continue
        # `path+file:///…/rcsa-fe#0.1.0`, or `…#name@0.1.0` where the name is not the folder's.
        url, _, version = msg["package_id"].partition("#")
        package = version.split("@")[0] if "@" in version else url.rsplit("/", 1)[-1]
        key = (package, msg["target"]["name"])
        if key in CHOSEN:
            runs.append((key, msg["executable"], os.path.dirname(msg["manifest_path"])))
    found = {k for k, _, _ in runs}
    missing = CHOSEN - found
    if missing:
        print(f"error: no test binary for {sorted(missing)}", file=sys.stderr)
        return 1
    failed = []
    for (package, target), exe, cwd in sorted(runs):
        start = time.monotonic()
        r = subprocess.run(["qemu-x86_64", "-cpu", "qemu64", exe], cwd=cwd)
        took = time.monotonic() - start
        print(f"== {package} {target} on qemu64 (SSE2): exit {r.returncode}, {took:.0f} s", flush=True)
        if r.returncode != 0:
            failed.append(f"{package}/{target}")
    if failed:
        print(f"error: failed without AVX/FMA: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
