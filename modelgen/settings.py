"""Generator and build settings (imported without SymPy or CasADi): the generator's are part of the
cache key; the machine flags (NATIVE_FLAGS, LIBRARY_FLAGS) only of the build stamp."""

GENERATOR_VERSION = "16"
# Every translation unit; the optimisation level per unit below.  -fopenmp-simd honours the lane
# unit's `#pragma omp simd` loops (and nothing else: no OpenMP runtime, no threads).
CFLAGS = ("-fPIC", "-std=c99", "-fopenmp-simd")
KERNEL_OPT = "-O2"                    # the hand-written kernels (modelgen/kernels/)
# The generated code in translation units compiled in parallel, each as much optimised as its
# calls need (a CasADi unit per group of kinds, opt_group below, and a planar model's lane unit):
# a 10-link planar model's C took 54 s at -O2 in one unit (3 s at -O0), most of it in functions
# that a plan calls a few thousand times (verification) or never (probes).
# The optimisation level changes no result: ISO C (-std=c99) contracts no multiply-adds at any
# level, so every function computes the same doubles.
OPT_GROUPS = (("", "-O2"),            # what the search, the checks and smoothing call
              ("_verify", "-O1"),     # inverse dynamics (timing, every candidate), momenta, CoM
              ("_other", "-O0"),      # the full equations (a few thousand calls a plan), probes, tests,
                                      # a many-joint model's satellite-angle block (its Hessian: 90 s
                                      # for 10 links at -O1)
              ("_refine", "-O1"),     # the refinement's blocks, evaluated every IPOPT iteration, of
                                      # models up to REFINE_OPT_MAX_JOINTS (-O2 is no faster)
              ("_lanes", "-O2"))      # planar models: the propagation's right-hand side in SIMD lanes
                                      # (modelgen.lanes), for the torque permutation
# The units a search calls in its inner loop (the first generated group and the kernels) are also
# compiled for this machine's instruction set: the 7-joint PVM extension costs a quarter less with
# AVX2 than with x86-64's SSE2 baseline.  It changes no result either: the code stays ISO C with
# no contraction and no -ffast-math, and libm picks its variant at run time whatever the flags.
# Without FMA instructions, though: GCC 12's vectoriser fuses a multiply with an add/subtract
# pair (vfmaddsub) even under -ffp-contract=off, which changed the 5-joint planar propagate in 11
# of 300 random calls.  -mno-fma makes that impossible on AVX2 and -mno-avx512f on AVX-512 CPUs
# (whose AVX512VL has fused instructions of its own); neither costs anything, since ISO C
# contracts nothing and the lanes are 256 bits wide.  It is a build setting, not part of the
# cache key: the generated C does not depend on it.
NATIVE_FLAGS = ("-march=native", "-mno-fma", "-mno-avx512f")
# And calls inside the library go direct instead of through its symbol table (no interposition of
# the library's own functions, which nothing here needs): a further 4 % off the 7-joint extension,
# the same doubles.  Kept in portable builds too; each flag is left out where the compiler refuses it.
LIBRARY_FLAGS = ("-fno-semantic-interposition",)
# The lane unit without errno: a sqrt that may set errno is a branch, which keeps its lane loop
# scalar (the 4- and 5-joint right-hand sides have square roots).  errno is all it changes.
UNIT_FLAGS = {"_lanes": ("-fno-math-errno",)}
NATIVE_UNITS = ("", "_lanes", "kernels")   # the generated groups "" and "_lanes", the hand-written kernels
PORTABLE_ENV = "SPACERRT_PORTABLE_BUILD"
"""Set to 1 to build without :data:`NATIVE_FLAGS` (a library for any CPU of the architecture)."""
REFINE_KINDS = ("refine_sat_angle", "refine_sat_angle_jacobian", "refine_sat_angle_hessian")
"""The refinement's satellite-angle block, compiled into planar models (:mod:`modelgen.nlp_blocks`)."""
SPATIAL_REFINE_KINDS = ("refine_attitude", "refine_attitude_jacobian")
"""The spatial refinement's attitude block, compiled into spatial models (:mod:`modelgen.nlp_blocks`):
its residual and Jacobian (the refinement leaves its curvature out)."""
SEPARATION_PREFIX = "refine_sep_"
"""Kinds of the refinement's compiled separation blocks: ``refine_sep_<pair kind>`` and its
``_jacobian`` and ``_hessian`` (:mod:`modelgen.nlp_blocks`)."""
VERIFY_KINDS = ("inverse_dynamics", "full_momentum", "full_com")
OTHER_KINDS = ("full_forward_dynamics", "sat_velocity", "tip_jacobian", "dynamic_jacobian", "reduced_inertia",
               "reduced_coriolis", "forward_dynamics", "full_mass_matrix")
SEPARATION_MAX_JOINTS = 5
"""Planar models with more joints get no compiled separation blocks (the refinement evaluates them
in CasADi's virtual machine): their C grows fast with the joints (a 10-joint model with them took
104 s to generate and compile instead of 18.5 s)."""
REFINE_OPT_MAX_JOINTS = 3
"""The refinement's compiled blocks go to the -O1 unit only in models of up to this many joints
(the paper's 3-joint robot); in larger ones they stay in the -O0 unit (the 7-joint spatial
attitude block's Jacobian: 22 s to compile at -O1 against 3 s, 4.4 ms an evaluation over 199
segments against 13.8, and 64 in CasADi's virtual machine).  -O1 makes them about three
times faster, but their C grows fast with the joints: the 5-joint model took 6.4 s to compile
with them at -O1 instead of 2.4 s, and the test suite builds about twenty models."""


def opt_group(kind: str, joints: int) -> str:
    """The suffix of the translation unit a generated function of this kind goes to, in a model
    of ``joints`` joints."""
    if kind in REFINE_KINDS or kind in SPATIAL_REFINE_KINDS or kind.startswith(SEPARATION_PREFIX):
        return "_refine" if joints <= REFINE_OPT_MAX_JOINTS else "_other"
    return "_verify" if kind in VERIFY_KINDS else "_other" if kind in OTHER_KINDS else ""


LANES = 4           # propagations per lane call: a 256-bit vector of doubles (AVX2)
# On a CPU with AVX-512 the lane unit is also compiled WIDE_LANES wide, in 512-bit vectors, for the
# torque permutation's groups (modelgen/kernels/lanes.c, propagate_lanes).  There a wide group costs
# about 1.2 narrow ones (the 3-joint right-hand side: 27 and 44 ns per lane, measured on an AMD EPYC
# with AVX-512), so 27 torques take 3 wide groups and a narrow one instead of 7 narrow groups; with
# AVX2 only, it would cost 2.  The PVM's lane calls (one or two extensions) stay narrow.  The wide
# unit leaves out WIDE_DROP of the native flags; its doubles are the narrow unit's (ISO C, no
# contraction), which the tests check, and the stamp records whether a library has it.
WIDE_LANES = 8
WIDE_DROP = ("-mno-avx512f",)
# Planar robots with more joints get no lane unit: their torque permutation (3^7 = 2187 and more
# propagations an extension) is too dear to plan with anyway, and the unit's compile time grows
# with the right-hand side (a 10-joint one doubled the model's compile, 15 to 28 s).  Their
# propagate_lanes runs the generated propagate torque by torque.
LANE_MAX_JOINTS = 6
RK4_SUBSTEPS = 4    # RK4 substeps per propagation; the states after each are returned
# The spatial generator's own settings (modelgen/spatial.py, spatial_math.py), here so that the
# cache key (modelgen/build.py) reads them without importing CasADi.
ATTITUDE_STEPS = 16     # RK4 steps of attitude_increment along one joint segment (error ~2e-8 for a 45 deg turn)
SNAP_BELOW = 1e-14      # constant matrix entries of the derivation below this are set to 0
SPATIAL_SETTINGS = {"attitude_steps": ATTITUDE_STEPS, "snap_below": SNAP_BELOW}   # part of the cache key
GAUSS_POINTS = 5    # Gauss-Legendre points of the satellite-angle line integral per segment
