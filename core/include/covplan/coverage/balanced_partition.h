// Balance computed, not waited for: the equitable partitions of Xi form a one-parameter family,
// and for the mass c0 below the first bar the rest follow from the cumulative workload C in one
// pass, psi_(i+1) = C^-1(C(psi_i) + M / N). This is where the paper's bar dynamics converge to
// with that bar pinned, without waiting for them.
//
//   std::vector<double> bars = BalancedBars(mass, 0.25 * mass.total() / n, n);
#ifndef COVPLAN_COVERAGE_BALANCED_PARTITION_H_
#define COVPLAN_COVERAGE_BALANCED_PARTITION_H_

#include <vector>

#include "covplan/coverage/pushed_mass.h"

namespace covplan {

// The n >= 1 bars where the cumulative mass reaches c0 + i M / n (modulo the total), as increasing
// angles in [0, 2 pi) (so the first is the one nearest angle 0 counter-clockwise, not always the
// one at c0). Every sector's workload is M / n to the angles' last place; bars that meet on an
// empty stretch are kept strictly apart.
std::vector<double> BalancedBars(const PushedMass& mass, double c0, int n);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_BALANCED_PARTITION_H_
