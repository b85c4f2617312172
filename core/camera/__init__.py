"""The real camera: a photo's lens from its EXIF, lens settings, focal length in pixels."""
