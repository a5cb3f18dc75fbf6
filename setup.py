"""The compiled kernels' extension module, declared for the platform wheel, and the list of the
kernel modules every wheel carries: the project's metadata is in pyproject.toml, the hooks in
build_hooks/kernels_backend.py."""

from kernels_backend import BuildKernels, ListKernels, kernel_extensions
from setuptools import setup

setup(ext_modules=kernel_extensions(), cmdclass={"build_ext": BuildKernels, "build_py": ListKernels})
