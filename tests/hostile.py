"""Hostile files' shared piece (tests/ is on the path, as for training_helpers): a pickle whose
loading writes a marker, the proof that a loader ran code."""

from pathlib import Path


class Payload:
    """Unpickling this writes a marker file: proof that a loader ran code."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (Path.write_text, (Path(self.marker), "pwned"))

