"""Importing feedback_models without torch names the extra to install (issue 31, item 4)."""

from __future__ import annotations

import subprocess
import sys


def test_import_without_torch_names_the_models_extra() -> None:
    # torch hidden in a fresh interpreter: sys.modules["torch"] = None makes `import torch`
    # raise ModuleNotFoundError, as on an install without the extra
    code = ("import sys\nsys.modules['torch'] = None\n"
            "try:\n    import feedback_models\n"
            "except ImportError as exc:\n    print(type(exc).__name__, exc)\n"
            "else:\n    print('imported')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert out.startswith("ImportError"), out
    assert 'pip install "asm-envs[models]"' in out, out
    assert "torch" in out, out
