import sys

from dispersion.cli import main

sys.exit(main())
