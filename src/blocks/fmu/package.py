"""Zip an FMU: modelDescription.xml, binaries/<platform>/, sources/ (FMI 3: buildDescription.xml)."""
from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path


def write_fmu(path: Path, model_description: str, binary: Path, binary_folder: str,
              sources: dict[str, str]) -> Path:
    """Write the FMU archive to ``path`` atomically (a half-written FMU never exists)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", model_description)
            z.write(binary, f"binaries/{binary_folder}/{binary.name}")
            for name, text in sorted(sources.items()):
                z.writestr(f"sources/{name}", text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
