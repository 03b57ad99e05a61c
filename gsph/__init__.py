"""gsph: free-surface flow by a Galerkin meshless SPH with moving-least-squares
shape functions, on PETSc."""
from .kernel_cache import use_source_keyed_cache

# before any module defines a kernel (gsph.kernel_cache says why)
use_source_keyed_cache()
