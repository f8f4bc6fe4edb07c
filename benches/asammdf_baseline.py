#!/usr/bin/env python3
"""asammdf baseline for the brakeval MDF4 ingest benchmark (benches/ingest.rs).

Usage:
    python3 benches/asammdf_baseline.py LOG.mf4              time MDF(LOG).to_dataframe()
    python3 benches/asammdf_baseline.py --deflate IN OUT     resave IN with transposed deflate

Prints one JSON line {"rows", "columns", "seconds"}: the shape of the data frame and the wall time
of `MDF(path).to_dataframe()` alone (not counting interpreter start-up and imports). With
--deflate, writes OUT as asammdf writes compressed files (DZ blocks, transposition + deflate),
so that brakeval's reader is timed on a file it did not write, too.
"""

import json
import sys
import time

from asammdf import MDF


def main():
    if sys.argv[1] == "--deflate":
        with MDF(sys.argv[2]) as mdf:
            mdf.save(sys.argv[3], overwrite=True, compression=2)
        return
    start = time.perf_counter()
    frame = MDF(sys.argv[1]).to_dataframe()
    seconds = time.perf_counter() - start
    print(json.dumps({"rows": int(frame.shape[0]), "columns": int(frame.shape[1]), "seconds": seconds}))


if __name__ == "__main__":
    main()
