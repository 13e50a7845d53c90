import sys

from dfiglab.cli import main

sys.exit(main())
