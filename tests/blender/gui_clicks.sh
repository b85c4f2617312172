#!/bin/sh
# Inside the virtual display: Blender with a window, and the driver clicking into it.
# gui_clicks.sh BLENDER HERE ZIP WORK SAMPLE [SCRIPT DRIVER [MORE...]]
#   SCRIPT runs inside Blender (default gui_clicks.py) with "-- ZIP WORK SAMPLE MORE...";
#   DRIVER (default gui_drive.py) runs beside it with "WORK".
BLENDER="$1"; HERE="$2"; ZIP="$3"; WORK="$4"; SAMPLE="$5"
SCRIPT="${6:-gui_clicks.py}"; DRIVER="${7:-gui_drive.py}"
if [ $# -ge 7 ]; then shift 7; else set --; fi
# Saved preferences with the splash off: no first-run Quick Setup over the viewport.
# Smooth view off: a view change (Numpad 3, Numpad .) is done at once, never mid-transition.
"$BLENDER" -b --python-expr "import bpy; p = bpy.context.preferences.view; p.show_splash = False; p.smooth_view = 0; bpy.ops.wm.save_userpref()" > "$WORK/prefs.log" 2>&1
"$BLENDER" --python "$HERE/$SCRIPT" -- "$ZIP" "$WORK" "$SAMPLE" "$@" > "$WORK/blender.log" 2>&1 &
pid=$!
if ! python3 "$HERE/$DRIVER" "$WORK" > "$WORK/drive.log" 2>&1; then
  echo "driver failed: $(cat "$WORK/drive.log")"
  kill "$pid" 2>/dev/null   # our Blender: it would wait for requests that never come
fi
wait $pid
cat "$WORK/blender.log"
