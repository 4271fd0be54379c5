"""Robot descriptions shipped with pinrobust: installed as the package data ``pinrobust.urdf``.

This folder stays at the top of the repository; pyproject.toml maps it to the package
``pinrobust.urdf`` (``[tool.setuptools.package-dir]``), so ``pip install .`` ships every
``*.urdf`` here and :func:`pinrobust.robot.shipped_urdf_dir` finds them with ``importlib.resources``.
"""
