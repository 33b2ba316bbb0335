"""Packaging beyond pyproject.toml: the shipped checkpoints travel inside the package.

The repository keeps them in ``checkpoints_stub/``; wheels and sdists carry that folder as
``ems/checkpoints/`` (found by ``ems.shipped``), so an installed ``ems`` has its models.
"""
from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["ems", "ems.*"]) + ["ems.checkpoints"],
    package_dir={"ems.checkpoints": "checkpoints_stub"},
    package_data={"ems.checkpoints": ["**/*"]},
)
