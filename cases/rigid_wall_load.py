"""The SPH droplet's rigid-wall pressure table of a case, for ANCM (``[load] rigid_wall_table``).

    .venv/bin/python cases/rigid_wall_load.py cases/case1.toml \\
        --out cases/loads/rigid-wall-packed-R0_24.h5

The same as ``ancm rigid-wall-table`` (see its ``--help``).
"""

import sys

from ancm_fenicsx.cli import main

if __name__ == "__main__":
    sys.exit(main(["rigid-wall-table", *sys.argv[1:]]))
