#include "covplan/coverage/sector_quadrature.h"

#include <cmath>
#include <tuple>

namespace covplan {

SectorQuadrature::SectorQuadrature(const PushedMass& mass) : mass_(mass) {}

double SectorQuadrature::SectorEnd(int i) const { return i + 1 < size() ? bars_[i + 1] : bars_[0] + 2 * M_PI; }

const SectorQuadrature::BarSlices& SectorQuadrature::SlicesAt(int bar, double angle) {
  BarSlices& s = slices_[bar];
  if (s.valid && s.angle == angle) return s;
  const double width = mass_.cell_bin_width();
  s.angle = angle;
  s.bin = static_cast<long>(std::floor(angle / width));
  std::tie(s.below, s.above) = mass_.Split(s.bin, angle);
  s.valid = true;
  return s;
}

void SectorQuadrature::Update(const std::vector<double>& bars) {
  const int n = static_cast<int>(bars.size());
  if (static_cast<int>(slices_.size()) != n) {
    slices_.assign(n, BarSlices());
    sectors_.assign(n, Sector());
  }
  std::vector<Sector> previous = std::move(sectors_);
  const std::vector<double> old = std::move(bars_);
  bars_ = bars;
  sectors_.assign(n, Sector());
  const double width = mass_.cell_bin_width();
  const long bins = mass_.cell_bins();
  for (int i = 0; i < n; ++i) {
    const double a = bars_[i], b = SectorEnd(i);
    const long ka = static_cast<long>(std::floor(a / width));
    const long kb = std::max(ka, static_cast<long>(std::floor(b / width)));
    Sector& s = sectors_[i];
    if (ka == kb) {
      // Both bars in one bin: one slice between them, kept while neither moves.
      const bool same =
          static_cast<int>(old.size()) == n && old[i] == a && (i + 1 < n ? old[i + 1] : old[0] + 2 * M_PI) == b;
      s.first = same ? std::move(previous[i].first) : mass_.Slice(ka, a, b);
      s.whole_begin = s.whole_end = ka + 1;
      continue;
    }
    s.first = SlicesAt(i, a).above;
    s.whole_begin = ka + 1;
    s.whole_end = kb;
    const int j = (i + 1) % n;
    const BarSlices& end = SlicesAt(j, bars_[j]);
    // The last sector ends at bar 0 one turn on: the same slice, in bin kb = bin(bar 0) + bins.
    if (i + 1 < n || end.bin + bins == kb) {
      s.last = end.below;
    } else {
      s.last = mass_.Slice(kb, kb * width, b);
    }
  }
}

}  // namespace covplan
