"""What is refused in an XML file before JSBSim reads it (aircraft files and scripts alike)."""

from __future__ import annotations

from pathlib import Path

from harness.errors import HarnessError


def refuse_entities(path: Path, text: str) -> None:
    """An XML entity declaration is refused: JSBSim does not expand it and would run with an empty value."""
    if "<!ENTITY" in text:
        raise HarnessError(f"{path} declares an XML entity (<!ENTITY ...>), which JSBSim does not expand; write the "
                           "value in place.")
