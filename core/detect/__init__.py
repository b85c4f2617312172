"""Joint detection from pixels: BlazePose (MediaPipe Pose, full model) run in plain numpy."""
