"""Check a release wheel's contents: the type stub, the py.typed marker, the
licence, the map data, a stripped extension (no symbol table, no debug
sections), and no test code (the pure-Python reference stays in tests/).
Usage: python wheel_contents.py WHEEL"""

import io
import sys
import zipfile

from elftools.elf.elffile import ELFFile

REQUIRED = ("context_discovery/_native.pyi", "context_discovery/py.typed",
            "context_discovery/worlds/maps/fourrooms.txt")

with zipfile.ZipFile(sys.argv[1]) as wheel:
    names = wheel.namelist()
    missing = [n for n in REQUIRED if n not in names]
    if not any(n.endswith(".dist-info/licenses/LICENSE") for n in names):
        missing.append("LICENSE")
    if missing:
        sys.exit(f"the wheel lacks {missing}")
    # the pure-Python reference is a test oracle (tests/reference/), not shipped
    shipped_tests = [n for n in names if "/reference/" in n or n.startswith("tests/")]
    if shipped_tests:
        sys.exit(f"the wheel ships test code: {shipped_tests[:3]}")
    (native,) = [n for n in names
                 if n.startswith("context_discovery/_native") and n.endswith(".so")]
    sections = [s.name for s in ELFFile(io.BytesIO(wheel.read(native))).iter_sections()]
    unstripped = [s for s in sections if s == ".symtab" or s.startswith(".debug")]
    if unstripped:
        sys.exit(f"{native} is not stripped: it has {unstripped}")
print(f"contents ok: {len(names)} files, {native} stripped")
