/* Included first when a planar model's lane unit is compiled a second time, SR_WIDE_LANES lanes wide
   for AVX-512 (modelgen/compile.py, wide_lane_flags; its functions renamed <robot>_rhs_lanes_wide and
   <robot>_rate_lanes_wide there): the model's configuration with SR_LANES replaced.  The unit's own
   #include "model_config.h" is then skipped by the header's guard. */
#ifndef SR_WIDE_LANES
#error "SR_WIDE_LANES (the wide unit's lane count) must be defined"
#endif
#include "model_config.h"
#ifndef SR_MODEL_CONFIG_H
#error "model_config.h lacks its guard SR_MODEL_CONFIG_H: the unit's own include would undo SR_LANES below"
#endif
#undef SR_LANES
#define SR_LANES SR_WIDE_LANES
