"""The single-photo end to end (``e2e_single_photo.py``) on the extension as a user installs it:
``blender --command extension install-file -r REPO -e ZIP`` ran before, in the same user folders
(``BLENDER_USER_*``), and this Blender found it enabled from the saved preferences.  Nothing is
installed here: the harness's ``install`` only checks that ``bl_ext.REPO.photo_pose`` is enabled and
loaded from the user folder.  Prints ``INSTALLED {json}``, then the end to end's ``RESULT``.

``blender -b --python-exit-code 1 --python e2e_installed.py -- REPO WORK SAMPLE.json``
"""

from __future__ import annotations

import json
import os
import runpy
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(HERE, os.pardir, os.pardir, "bench")]  # harness
import harness  # noqa: E402

repo = harness.args()[0]
harness.MODULE = f"bl_ext.{repo}.photo_pose"


def installed(_zip_path: str, _user_dir: str) -> list[str]:
    import addon_utils
    import bpy

    module = harness.MODULE
    enabled = module in bpy.context.preferences.addons
    _default, loaded = addon_utils.check(module)
    path = getattr(sys.modules.get(module), "__file__", None)
    report = {"module": module, "enabled": enabled, "loaded": loaded, "file": path,
              "user_extensions": os.environ.get("BLENDER_USER_EXTENSIONS")}
    print("INSTALLED " + json.dumps(report), flush=True)
    return ["FINISHED"] if enabled and loaded else [f"NOT ENABLED: {module}"]


harness.install = installed
runpy.run_path(os.path.join(HERE, "e2e_single_photo.py"), run_name="__main__")
