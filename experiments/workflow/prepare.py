"""One input of a study (a generated, repaired, cut or placed mesh).

    prepare.py --status STATUS.json --mesh MESH [--timeout S] [--inputs STATUS...] -- COMMAND...

Runs COMMAND, which writes MESH (the blend program writes atomically), and
writes STATUS.json atomically: the exit code, the error message, the mesh's
SHA-256 and vertex count. It exits 0 when the command fails too: the cases
that need this input become failure rows of the table (run_case.py), and the
rest of the study goes on. A COMMAND still running after S seconds is
killed: exit code 124, message "timeout after S s". A COMMAND stopped by
SIGINT, SIGTERM or SIGHUP (from outside) writes no status: this exits 1.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study as st  # noqa: E402
from run_case import (exit_if_stopped, failed_input, last_error, run_command,  # noqa: E402
                      timeout_text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--status", required=True)
    ap.add_argument("--mesh", required=True)
    ap.add_argument("--inputs", nargs="*", default=[],
                    help="status files of the inputs COMMAND reads: when one failed, COMMAND "
                         "does not run and STATUS.json carries that failure")
    ap.add_argument("--timeout", type=float, help="seconds COMMAND may run")
    ap.add_argument("command", nargs=argparse.REMAINDER)
    args = ap.parse_args()
    cmd = args.command[1:] if args.command[:1] == ["--"] else args.command
    os.makedirs(os.path.dirname(args.mesh) or ".", exist_ok=True)
    failed = failed_input(args.inputs)
    if failed:
        st.write_atomic(args.status, json.dumps(failed, indent=1, sort_keys=True) + "\n")
        return
    r = run_command(cmd, args.timeout)
    exit_if_stopped(r)
    st.write_atomic(args.status + ".log", "$ " + " ".join(cmd) + "\n" + r.stdout + r.stderr)
    message = timeout_text(args.timeout) if r.timed_out else \
        "" if r.returncode == 0 else last_error(r.stderr, r.returncode)
    status = {"command": [os.path.basename(cmd[0])] + cmd[1:], "exit_code": r.returncode,
              "message": message, "mesh": args.mesh}
    if r.returncode == 0:
        status.update(sha256=st.sha256(args.mesh), vertices=st.count_vertices(args.mesh))
    st.write_atomic(args.status, json.dumps(status, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
