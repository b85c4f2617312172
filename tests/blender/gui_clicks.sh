#!/bin/sh
# Inside the virtual display: Blender with a window, and the driver clicking into it.
# gui_clicks.sh BLENDER HERE ZIP WORK SAMPLE
BLENDER="$1"; HERE="$2"; ZIP="$3"; WORK="$4"; SAMPLE="$5"
# Saved preferences with the splash off: no first-run Quick Setup over the viewport.
"$BLENDER" -b --python-expr "import bpy; bpy.context.preferences.view.show_splash = False; bpy.ops.wm.save_userpref()" > "$WORK/prefs.log" 2>&1
"$BLENDER" --python "$HERE/gui_clicks.py" -- "$ZIP" "$WORK" "$SAMPLE" > "$WORK/blender.log" 2>&1 &
pid=$!
if ! python3 "$HERE/gui_drive.py" "$WORK" > "$WORK/drive.log" 2>&1; then
  echo "driver failed: $(cat "$WORK/drive.log")"
  kill "$pid" 2>/dev/null   # our Blender: it would wait for requests that never come
fi
wait $pid
cat "$WORK/blender.log"
