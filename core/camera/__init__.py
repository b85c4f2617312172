"""The real camera: a photo's lens from its EXIF, lens settings, focal length in pixels.

- :mod:`.exif`: a photo's lens facts (the public reader);
- :mod:`.exif_containers`: the EXIF block found in JPEG, PNG and HEIF;
- :mod:`.exif_tiff`: the TIFF tags read, every length and offset checked;
- :mod:`.lens`: lens settings to a focal length in pixels.
"""
