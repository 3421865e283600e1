"""Generator and build settings (imported without SymPy or CasADi): the generator's are part of the
cache key; the machine flags (NATIVE_FLAGS, LIBRARY_FLAGS) only of the build stamp."""

GENERATOR_VERSION = "11"
CFLAGS = ("-fPIC", "-std=c99")       # every translation unit; the optimisation level per unit below
KERNEL_OPT = "-O2"                    # the hand-written kernels (modelgen/kernels/)
# The generated code in three translation units, compiled in parallel, each as much optimised as
# its calls need: a 10-link planar model's C took 54 s at -O2 in one unit (3 s at -O0), most of
# it in functions that a plan calls a few thousand times (verification) or never (probes).
# The optimisation level changes no result: ISO C (-std=c99) contracts no multiply-adds at any
# level, so every function computes the same doubles.
OPT_GROUPS = (("", "-O2"),            # what the search, the checks and smoothing call
              ("_verify", "-O1"),     # inverse dynamics (timing, every candidate), momenta, CoM
              ("_other", "-O0"))      # the full equations (a few thousand calls a plan), probes, tests,
                                      # the refinement's block (its Hessian: 90 s for 10 links at -O1)
# The units a search calls in its inner loop (the first generated group and the kernels) are also
# compiled for this machine's instruction set: the 7-joint PVM extension costs a quarter less with
# AVX2 than with x86-64's SSE2 baseline.  It changes no result either: the code stays ISO C with
# no contraction and no -ffast-math, and libm picks its variant at run time whatever the flags.
# Without FMA instructions, though: GCC 12's vectoriser fuses a multiply with an add/subtract
# pair (vfmaddsub) even under -ffp-contract=off, which changed the 5-joint planar propagate in 11
# of 300 random calls; -mno-fma makes that impossible and costs nothing, since ISO C contracts
# nothing anyway.  It is a build setting, not part of the cache key: the generated C does not
# depend on it.
NATIVE_FLAGS = ("-march=native", "-mno-fma")
# And calls inside the library go direct instead of through its symbol table (no interposition of
# the library's own functions, which nothing here needs): a further 4 % off the 7-joint extension,
# the same doubles.  Kept in portable builds too; each flag is left out where the compiler refuses it.
LIBRARY_FLAGS = ("-fno-semantic-interposition",)
NATIVE_UNITS = ("", "kernels")        # the generated group "" and the hand-written kernels
PORTABLE_ENV = "SPACERRT_PORTABLE_BUILD"
"""Set to 1 to build without :data:`NATIVE_FLAGS` (a library for any CPU of the architecture)."""
REFINE_KINDS = ("refine_sat_angle", "refine_sat_angle_jacobian", "refine_sat_angle_hessian")
"""The refinement's satellite-angle block, compiled into planar models (:mod:`modelgen.nlp_blocks`)."""
VERIFY_KINDS = ("inverse_dynamics", "full_momentum", "full_com")
OTHER_KINDS = ("full_forward_dynamics", "sat_velocity", "tip_jacobian", "dynamic_jacobian", "reduced_inertia",
               "reduced_coriolis", "forward_dynamics", "full_mass_matrix", *REFINE_KINDS)


def opt_group(kind: str) -> str:
    """The suffix of the translation unit a generated function of this kind goes to."""
    return "_verify" if kind in VERIFY_KINDS else "_other" if kind in OTHER_KINDS else ""
RK4_SUBSTEPS = 4    # RK4 substeps per propagation; the states after each are returned
GAUSS_POINTS = 5    # Gauss-Legendre points of the satellite-angle line integral per segment
