"""Vision: the shared camera model, the marker layout and (later) detection and pose."""
