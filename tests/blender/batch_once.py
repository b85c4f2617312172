"""One batch run inside Blender (a bpy venv), for the signal fault test: install the built
extension, then ``cli.main(BATCH ARGS...)``; exits with the batch's status.  Prints ``READY`` once
the batch is about to start (the test times its signals from there).

``python batch_once.py ZIP USER_DIR -- batch --keypoints ... --out ...``
"""

from __future__ import annotations

import os
import sys

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)),  # the scripts beside this one
                os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "bench")]  # harness
import harness  # noqa: E402

zip_path, user_dir = sys.argv[1:3]
argv = sys.argv[sys.argv.index("--") + 1:]
harness.isolate(user_dir)
import bpy  # noqa: E402,F401

harness.install(zip_path, user_dir)
cli = harness.submodule("cli")
print("READY", flush=True)
code = cli.main(argv)
sys.stdout.flush()
sys.stderr.flush()
os._exit(code)          # (no interpreter teardown: the status is the batch's)
