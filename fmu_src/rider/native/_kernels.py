"""The native kernels' helper, :mod:`native_kernels`, as this package reaches it: relatively.

Here it hands that module on.  Inside an FMU the builder puts that module's own file here instead, so
that the FMU imports no module of the project by its global name (a host's own copy stays the host's).
"""

from native_kernels import KERNELS, CompileError, Kernel, KernelError, Library

__all__ = ["KERNELS", "CompileError", "Kernel", "KernelError", "Library"]
