"""Packaging beyond pyproject.toml: the shipped data go into the wheel as package data.

The top-level ``resources/`` (cable library, gripper catalogue, plug meshes) and
``samples/`` folders are installed as ``solver/resources`` and ``solver/samples``, beside
each other as in the checkout, so the samples' relative paths (``../../resources/...``)
hold in both layouts; :mod:`solver.library` finds them through ``importlib.resources``.
"""

from setuptools import find_packages, setup

DATA = {"solver.resources": "resources", "solver.samples": "samples"}

setup(
    packages=find_packages(include=["solver*", "desktop*"]) + list(DATA),
    package_dir=DATA,
    package_data={"solver": ["py.typed"], **{pkg: ["**/*"] for pkg in DATA}},
    exclude_package_data={pkg: ["**/__pycache__/*", "**/*.pyc"] for pkg in DATA},
)
