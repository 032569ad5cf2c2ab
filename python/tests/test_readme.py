"""The README's Python example runs as printed (README.md, "Python: `import nfoc`")."""
import os
import re

import numpy as np


def test_readme_example_runs():
    readme = os.path.join(os.path.dirname(__file__), "..", "..", "README.md")
    with open(readme, encoding="utf-8") as f:
        blocks = re.findall(r"```python\n(.*?)```", f.read(), re.S)
    example = [b for b in blocks if "import nfoc" in b or "import numpy as np, nfoc" in b]
    assert example, "README.md has no Python example"
    scope = {}
    exec(compile(example[0], "README.md", "exec"), scope)  # noqa: S102 - our own README
    # What its comments say: K_l of the paper, a stable 60 deg run, the map's shape.
    np.testing.assert_allclose(scope["K"][0], [-1.391, -1.449, -59.848, -7.168, -0.5], atol=5e-4)
    assert scope["r"].stable and scope["r"].x.shape == (5, 10001)
    assert scope["b"]["stable_map"].shape == (19, 19)
