"""Small result tables on disk: CSV rows read back as Python values, and a folder's ``meta.json``
(what the generated docs and the reproduce report are rendered from)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

from pathfollow.errors import ValidationError


def read_rows(path: Path) -> list[dict[str, Any]]:
    import pandas as pd

    if Path(path).stat().st_size <= 1:  # an empty table is written as a lone newline
        return []
    frame = pd.read_csv(path, keep_default_na=False, na_values=[""])
    rows = frame.astype(object).where(frame.notna(), None).to_dict("records")
    for r in rows:  # CSV booleans and integers back to Python values
        for k, v in r.items():
            if isinstance(v, str) and v in ("True", "False"):
                r[k] = v == "True"
            elif hasattr(v, "item"):
                r[k] = v.item()
    return rows


def write_rows(path: Path, rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> None:
    import pandas as pd

    from pathfollow.io import write_frame_csv

    write_frame_csv(path, pd.DataFrame(list(rows), columns=list(columns) if columns else None))


def read_meta(data: Path) -> dict[str, Any]:
    if not (data / "meta.json").is_file():
        raise ValidationError("docs data", str(data), "has no meta.json")
    return json.loads((data / "meta.json").read_text())
