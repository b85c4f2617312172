"""Where is a sidebar button on the screen?  Blender's own hit test answers (runs inside Blender).

Blender draws its UI itself, and its Python API gives no button rectangles: a panel's layout is
computed in C at draw time.  Computing positions from ``ui_scale`` and our panel's rows would
break with every theme, version, DPI or layout change (and 4.3 and 5.2 already differ), and
matching pictures in a screenshot breaks the same way.  So we ask Blender which button is where:

1. ``Window.cursor_warp`` puts the pointer on a point of the sidebar;
2. after one pass of Blender's event loop (a timer returns), the UI has made the button under
   the pointer its *active* button, exactly as it does for a user's hover;
3. with the sidebar as context region, ``ui.copy_data_path_button(full_path=True)`` names a
   property button (``bpy.data.scenes["Scene"].photo_pose.figures[0].s``) and
   ``ui.copy_python_command_button`` an operator button with its properties
   (``bpy.ops.photo_pose.flip_near_end(segment="left_forearm")``), through the clipboard.

A sweep down the middle of the sidebar (every 3 px) finds every row; a sweep along one row
(every 2 px) finds buttons that sit beside others, such as the flip arrows in the segment list.
The centre of the run of points that named the wanted button is probed once more after a longer
wait, and only then handed to the driver, which clicks there with real X events (xdotool).  So a
target is found by what it *is*, whatever its size or place; when it is scrolled out of the
sidebar, it is simply not found, and the driver scrolls the sidebar a page (Page Down with the
pointer over an operator button that the sweep found, ``scroll_at``).

Everything here is a generator: ``yield seconds`` hands control back to Blender's event loop
(the caller runs it from a ``bpy.app.timers`` callback) and ``return`` gives the answer.
"""

from __future__ import annotations

import bpy

ROW_STEP = 3      # px between probes down the sidebar (rows are ~20 px at ui_scale 1)
COLUMN_STEP = 2   # px between probes along a row (icon buttons are ~20 px wide)
FULL_ROW = 12     # px a button's run spans when it is wholly in view (a ~20 px row, less its borders)
EDGE = 8          # px a clicked button's middle keeps from the sidebar's top and bottom


def probe(window, area, region) -> str | None:
    """What the button under the pointer is, or None (see the module docstring)."""
    wm = bpy.context.window_manager
    with bpy.context.temp_override(window=window, area=area, region=region):
        for op, kwargs in ((bpy.ops.ui.copy_data_path_button, {"full_path": True}),
                           (bpy.ops.ui.copy_python_command_button, {})):
            if op.poll():
                wm.clipboard = ""
                op(**kwargs)
                if wm.clipboard:
                    return wm.clipboard
    return None


def sweep(window, area, region, points):
    """Probe each point in turn; return ``[(point, id or None)]``."""
    results = []
    last = object()
    window.cursor_warp(*points[0])
    yield 0.1                                   # the first warp may jump far: let it arrive
    for point in points:
        window.cursor_warp(*point)
        yield 0.0
        found = probe(window, area, region)
        if found != last:                       # a boundary: confirm after one more event loop
            yield 0.02
            found = probe(window, area, region)
        results.append((point, found))
        last = found
    return results


def runs(results, axis: int):
    """Group consecutive equal answers: ``[(id, first, last)]`` along ``axis`` (0 x, 1 y)."""
    groups = []
    for point, found in results:
        if groups and groups[-1][0] == found:
            groups[-1][2] = point[axis]
        else:
            groups.append([found, point[axis], point[axis]])
    return [tuple(g) for g in groups if g[0] is not None]


def matches(found: str, want: str) -> bool:
    """``want`` names a button by the start of its id (an operator: ``bpy.ops.x.y(``) or its
    end (a property: ``.figures[0].s``, which ``.figures[0].segment_index`` does not end with)."""
    return found.startswith(want) or found.endswith(want)


def locate(window, area, region, want: str, row: str | None = None):
    """Find the button whose id ``matches`` ``want``; if it is not in the sidebar's middle
    column, look along the row of the button that matches ``row``.  Returns a dict:
    ``found``, ``id``, ``x``, ``y`` (window pixels, origin top left, as X11 sees them),
    ``span`` (the run of pixels that named it) and ``seen`` (every id the sweeps met)."""
    top, bottom = region.y + region.height - 2, region.y + 1
    middle = region.x + region.width // 2
    column = yield from sweep(window, area, region, [(middle, y) for y in range(top, bottom, -ROW_STEP)])
    seen = runs(column, 1)

    def whole(a: int, b: int) -> bool:
        # a button cut by the sidebar's top or bottom edge (a short run, its middle near the edge)
        # is not clicked -- a click there may land on the region's edge: the driver scrolls first
        mid = (a + b) / 2
        return abs(a - b) >= FULL_ROW and mid - bottom >= EDGE and top - mid >= EDGE

    hit = next(((found, middle, (a + b) // 2, (a, b)) for found, a, b in seen
                if matches(found, want) and whole(a, b)), None)
    if hit is None and row is not None:
        anchor = next(((a + b) // 2 for found, a, b in seen if matches(found, row) and whole(a, b)), None)
        if anchor is not None:
            left, right = region.x + 1, region.x + region.width - 2
            line = yield from sweep(window, area, region, [(x, anchor) for x in range(left, right, COLUMN_STEP)])
            along = runs(line, 0)
            seen += along
            hit = next(((found, (a + b) // 2, anchor, (a, b)) for found, a, b in along if matches(found, want)), None)
    answer = {"found": False, "want": want, "seen": [found for found, _, _ in seen]}
    # Where Page Down/Up scroll the sidebar itself: over an operator button of the middle column
    # (over a list they would go to the list; beside the panel, to the 3D view).
    buttons = [(abs((a + b) / 2 - (top + bottom) / 2), (a + b) // 2) for found, a, b in runs(column, 1)
               if found.startswith("bpy.ops.")]
    if buttons:
        answer["scroll_at"] = [middle, window.height - 1 - min(buttons)[1]]
    if hit is None:
        return answer
    found, x, y, span = hit
    window.cursor_warp(x, y)
    yield 0.15
    again = probe(window, area, region)        # the point handed out names the button itself
    answer.update(found=again == found, id=found, again=again, x=x, y=window.height - 1 - y, span=span)
    return answer
