// The quadrature of integrals over the sectors of a partition of Xi: a sector's nodes are the
// cells of the bins wholly inside it (PushedMass::cells) and the exact slices of the bins its two
// bars cut (PushedMass::Slice), so that they carry exactly its workload, with the centres and
// spreads of its real mass. Update keeps the slices of the bars that did not move.
//
//   SectorQuadrature q(mass);
//   q.Update(bars);
//   q.ForEach(i, [&](const MassNode& node, int cell) { ... });   // cell: index in mass.cells(), or -1
#ifndef COVPLAN_COVERAGE_SECTOR_QUADRATURE_H_
#define COVPLAN_COVERAGE_SECTOR_QUADRATURE_H_

#include <vector>

#include "covplan/coverage/pushed_mass.h"

namespace covplan {

class SectorQuadrature {
 public:
  explicit SectorQuadrature(const PushedMass& mass);  // `mass` must outlive this

  // bars  N >= 1 angles, increasing, bars.back() < bars.front() + 2 pi: sector i runs from
  //       bars[i] to bars[i + 1] (the last to bars[0] + 2 pi).
  void Update(const std::vector<double>& bars);

  int size() const { return static_cast<int>(bars_.size()); }
  const std::vector<double>& bars() const { return bars_; }
  const PushedMass& mass() const { return mass_; }
  // Unwrapped angle where sector i ends.
  double SectorEnd(int i) const;

  // Calls visit(node, cell) for every node of sector i; cell is the node's index in
  // mass().cells() for a whole cell, -1 for a slice.
  template <class Visit>
  void ForEach(int i, Visit&& visit) const {
    const Sector& s = sectors_[i];
    for (const MassNode& n : s.first) visit(n, -1);
    const std::vector<MassNode>& cells = mass_.cells();
    const std::vector<int>& start = mass_.bin_start();
    const int bins = mass_.cell_bins();
    for (long k = s.whole_begin; k < s.whole_end; ++k) {
      const int b = static_cast<int>(((k % bins) + bins) % bins);
      for (int c = start[b]; c < start[b + 1]; ++c) visit(cells[c], c);
    }
    for (const MassNode& n : s.last) visit(n, -1);
  }
  // The same with one node per whole bin (PushedMass::bin_summaries): a coarse first look. The
  // second argument is the bin's index for a bin summary, -1 for a slice.
  template <class Visit>
  void ForEachCoarse(int i, Visit&& visit) const {
    const Sector& s = sectors_[i];
    for (const MassNode& n : s.first) visit(n, -1);
    const std::vector<MassNode>& bins = mass_.bin_summaries();
    const int count = mass_.cell_bins();
    for (long k = s.whole_begin; k < s.whole_end; ++k) {
      const int b = static_cast<int>(((k % count) + count) % count);
      visit(bins[b], b);
    }
    for (const MassNode& n : s.last) visit(n, -1);
  }

 private:
  struct BarSlices {
    double angle = 0;
    long bin = 0;                        // unwrapped bin index of the bar
    std::vector<MassNode> below, above;  // the bin's parts on either side of the bar
    bool valid = false;
  };
  struct Sector {
    std::vector<MassNode> first, last;    // slices at its start and end (or the one slice between)
    long whole_begin = 0, whole_end = 0;  // unwrapped bins wholly inside
  };
  const BarSlices& SlicesAt(int bar, double angle);
  const PushedMass& mass_;
  std::vector<double> bars_;
  std::vector<BarSlices> slices_;
  std::vector<Sector> sectors_;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_SECTOR_QUADRATURE_H_
