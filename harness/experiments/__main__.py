"""python -m harness.experiments ... (until `python -m harness experiments` dispatches here)."""
import sys

from harness.experiments.cli import main

sys.exit(main())
