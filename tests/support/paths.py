"""Where the repository's parts are, for tests that read shipped files."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "planar"
SCENES = EXAMPLES / "heldout" / "scenes"
SPATIAL = ROOT / "examples" / "spatial"
