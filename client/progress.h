// A one-line progress bar for long operations (map builds): stage, percent and elapsed time,
// redrawn in place on a terminal; silent when stderr is not a terminal or with --quiet.
//
//   ProgressBar bar(err, quiet);
//   bar.Update("mesh", 0.3);
//   bar.Finish();
#ifndef COVPLAN_CLIENT_PROGRESS_H_
#define COVPLAN_CLIENT_PROGRESS_H_

#include <chrono>
#include <ostream>
#include <string_view>

namespace covplan {

class ProgressBar {
 public:
  // Draws only when `err` is std::cerr on a terminal and not `quiet`.
  ProgressBar(std::ostream& err, bool quiet);
  void Update(std::string_view stage, double fraction);
  void Finish();  // ends the line

 private:
  std::ostream& err_;
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace covplan

#endif  // COVPLAN_CLIENT_PROGRESS_H_
