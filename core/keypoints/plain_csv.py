"""Plain CSV: ``frame,joint,u,v[,confidence]`` with a header line, one row per joint and frame.

Joint names are the target model's observed joints (``taylor_human`` unless
another model is given); pixels, top-left origin, v down.  Empty ``u``/``v``
cells mark the joint missing; an empty or absent confidence is 1.0.  The
columns may come in any order; other columns are ignored (with a warning).
"""

from __future__ import annotations

import math

from ..errors import InputError
from ..model import Model
from . import csvtable, checks
from .layouts import model_layout
from .raw import FileResult, RawFrame

DEFAULT_MODEL = "taylor_human"
COLUMNS = ("frame", "joint", "u", "v", "confidence")


def _joint(model: Model, text: str, where: str) -> int:
    name = text.strip()
    if name in model.midpoints:
        raise InputError(f"{where}: joint '{name}' is the midpoint of {' and '.join(model.midpoints[name])}; "
                         "it is computed, don't give it")
    try:
        return model.observed.index(name)
    except ValueError:
        raise InputError(f"{where}: model '{model.name}' has no joint {checks.describe(name)} "
                         f"(known: {', '.join(model.observed)})") from None


def read(path: str, model: Model) -> FileResult:
    """The frames of the plain CSV file ``path``, joints named as in ``model``."""
    table = csvtable.read(path)
    frame_col, joint_col, u_col, v_col = table.require("frame", "joint", "u", "v")
    conf_col = table.column("confidence")
    count = len(model.observed)
    frames: dict[int, RawFrame] = {}
    first_line: dict[tuple[int, int], int] = {}
    for line, cells in table.rows:
        where = f"{path}:{line}"
        frame = checks.text_frame_number(csvtable.cell(cells, frame_col), f"{where}: frame")
        joint = _joint(model, csvtable.cell(cells, joint_col), where)
        if (frame, joint) in first_line:
            raise InputError(f"{where}: joint '{model.observed[joint]}' of frame {frame} is already "
                             f"given on line {first_line[frame, joint]}")
        first_line[frame, joint] = line
        u = checks.text_number(csvtable.cell(cells, u_col), f"{where}: u")
        v = checks.text_number(csvtable.cell(cells, v_col), f"{where}: v")
        confidence = checks.text_number(csvtable.cell(cells, conf_col), f"{where}: confidence")
        if frame not in frames:
            frames[frame] = RawFrame(frame, where, where, [[math.nan] * (3 * count)])
        if u is None or v is None:
            continue
        frames[frame].people[0][3 * joint:3 * joint + 3] = [u, v, 1.0 if confidence is None else confidence]
    if not frames:
        raise InputError(f"{path}: no data rows after the header")
    warnings = []
    extra = [name for name in table.header if name not in COLUMNS]
    if extra:
        warnings.append(f"{path}:{table.header_line}: column(s) {', '.join(map(repr, extra))} ignored"[:300])
    return FileResult(path, model_layout(model).name, list(frames.values()), warnings)
