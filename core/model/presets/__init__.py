"""Bundled skeleton models as JSON files (data only; see ``core.model``)."""
