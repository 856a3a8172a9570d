"""Build the native part of cosim at install time (the metadata is in pyproject.toml).

``cosim/native/_native*.so`` holds the stepping kernel and the isolation proxy: plain C
loaded with ctypes, so installing needs a C compiler once and running never does.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "cosim.native._native",
            sources=["cosim/native/kernel.c", "cosim/native/isolate.c", "cosim/native/sandbox.c"],
            extra_compile_args=["-O2", "-ffp-contract=off", "-std=c99"],
        ),
        # the FMU binary of libcosim's functions (LinearTransformation, Sum, VectorSum) for OSP
        # system structures: cosim/osp/functions.py packs it into an FMU per function
        Extension(
            "cosim.native._functions",
            sources=["cosim/native/functions.c"],
            extra_compile_args=["-O2", "-ffp-contract=off", "-std=c99", "-fvisibility=hidden"],
        ),
    ]
)
