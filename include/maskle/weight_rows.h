// Dense per-vertex weight rows: #V x #J floats, row v at [v * J, (v + 1) * J).
#pragma once
#include <vector>

#include "maskle/uninitialised.h"

namespace maskle {

// Every producer (transfer_weights, envelope_weights, smooth_weights) writes all of its elements
// in its parallel loops, so the rows are not zero-filled first.
using WeightRows = std::vector<float, UninitialisedAllocator<float>>;

}  // namespace maskle
