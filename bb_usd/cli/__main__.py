import sys

from bb_usd.cli import main

sys.exit(main())
