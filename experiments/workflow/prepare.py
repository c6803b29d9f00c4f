"""One input of a study (a generated, repaired, cut or placed mesh).

    prepare.py --status STATUS.json --mesh MESH [--inputs STATUS...] -- COMMAND...

Runs COMMAND, which writes MESH (the blend program writes atomically), and
writes STATUS.json atomically: the exit code, the error message, the mesh's
SHA-256 and vertex count. It exits 0 when the command fails too: the cases
that need this input become failure rows of the table (run_case.py), and the
rest of the study goes on.
"""

import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study as st  # noqa: E402
from run_case import failed_input, last_error  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--status", required=True)
    ap.add_argument("--mesh", required=True)
    ap.add_argument("--inputs", nargs="*", default=[],
                    help="status files of the inputs COMMAND reads: when one failed, COMMAND "
                         "does not run and STATUS.json carries that failure")
    ap.add_argument("command", nargs=argparse.REMAINDER)
    args = ap.parse_args()
    cmd = args.command[1:] if args.command[:1] == ["--"] else args.command
    os.makedirs(os.path.dirname(args.mesh) or ".", exist_ok=True)
    failed = failed_input(args.inputs)
    if failed:
        st.write_atomic(args.status, json.dumps(failed, indent=1, sort_keys=True) + "\n")
        return
    r = subprocess.run(cmd, capture_output=True, text=True)
    st.write_atomic(args.status + ".log", "$ " + " ".join(cmd) + "\n" + r.stdout + r.stderr)
    status = {"command": [os.path.basename(cmd[0])] + cmd[1:], "exit_code": r.returncode,
              "message": "" if r.returncode == 0 else last_error(r.stderr, r.returncode),
              "mesh": args.mesh}
    if r.returncode == 0:
        status.update(sha256=st.sha256(args.mesh), vertices=st.count_vertices(args.mesh))
    st.write_atomic(args.status, json.dumps(status, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
