"""C for the compiled engine: the native tick loop, the library blocks' kernels, and the build.

:mod:`blocks.codegen.build` compiles C sources (real ``.c``/``.h`` files in the package, read by
:mod:`blocks.codegen.csource`) into a private cache and loads them with ctypes;
:mod:`blocks.codegen.runner` runs whole chunks of ticks in one C call when every step of a run's
plan has a native form; :mod:`blocks.codegen.native_kernels` gives the library blocks theirs.
"""
