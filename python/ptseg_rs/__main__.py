"""`python -m ptseg_rs` is the `ptseg` command."""

import sys

from .cli import main

sys.exit(main())
