#pragma once
// Everything a host code needs to embed the impsph kernels.
#include "impsph/aligned.hpp"
#include "impsph/cell_list.hpp"
#include "impsph/evaluators.hpp"
#include "impsph/operators.hpp"
#include "impsph/pair_loop.hpp"
#include "impsph/particles.hpp"
#include "impsph/reduce.hpp"
#include "impsph/sweep.hpp"
#include "impsph/wendland.hpp"
