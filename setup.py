from setuptools import setup

setup(
    name="gsph",
    version="0.1.0",
    description="Galerkin meshless SPH with moving-least-squares shape functions on PETSc",
    packages=["gsph", "gsph.generated", "solvers", "cases"],
    # the reference data the cases and gsph-validate compare against
    package_data={"cases": ["data/*.csv"]},
    python_requires=">=3.9",
    install_requires=[],  # PETSc, petsc4py, mpi4py, h5py, numpy come from Debian; see Makefile
    entry_points={"console_scripts": ["gsph=solvers.run:main",
                                      "gsph-study=solvers.study:main",
                                      "gsph-validate=solvers.validate:main"]},
)
