"""The compiled kernels' extension module, declared for the platform wheel: the project's
metadata is in pyproject.toml, the build of the module in build_hooks/kernels_backend.py."""

from kernels_backend import BuildKernels, kernel_extensions
from setuptools import setup

setup(ext_modules=kernel_extensions(), cmdclass={"build_ext": BuildKernels})
