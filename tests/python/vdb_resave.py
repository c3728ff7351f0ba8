"""Re-save a .vdb with Debian's pyopenvdb: readAll, then write every grid and
the file metadata to a new file (as a user's script would).

usage: vdb_resave.py IN OUT [half]
`half`: every grid saved as half floats. Exit 77 when pyopenvdb is missing.
"""
import sys

try:
    import pyopenvdb as vdb
except ImportError as e:  # pragma: no cover
    print(f"pyopenvdb missing: {e}", file=sys.stderr)
    sys.exit(77)

grids, meta = vdb.readAll(sys.argv[1])
if len(sys.argv) > 3 and sys.argv[3] == "half":
    for g in grids:
        g.saveFloatAsHalf = True
vdb.write(sys.argv[2], grids=grids, metadata=meta)
