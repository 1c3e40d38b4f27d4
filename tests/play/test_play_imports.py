"""pygame stays inside ioda.play: `import ioda` and ioda-report never load it."""

import subprocess
import sys


def test_import_ioda_and_the_report_do_not_load_pygame():
    code = ("import sys, ioda, ioda.report.cli, ioda.report.study; "
            "assert 'pygame' not in sys.modules, 'pygame was imported'")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)
