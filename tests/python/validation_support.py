"""What the validation tests share: the repository root and addon/ on sys.path (for
`validation` and `head_recon.core`), the native core as a fixture (imported with the add-on
when it is on sys.path, else from addon/head_recon/ directly) and the generic head template
as a fixture."""
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
for _path in (ROOT, os.path.join(ROOT, "addon")):  # `validation`, and `head_recon` (no bpy in its core)
    if _path not in sys.path:
        sys.path.insert(0, _path)


@pytest.fixture(scope="module")
def core():
    try:
        from head_recon import _native
    except ImportError:
        sys.path.insert(0, os.path.join(ROOT, "addon", "head_recon"))
        import _native
    return _native


@pytest.fixture(scope="module")
def template(core):
    return core.load_template(os.path.join(ROOT, "blend_templates"))
