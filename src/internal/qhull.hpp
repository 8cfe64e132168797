// One qhull run over d-dimensional points (internal to the library): qhull's reentrant state,
// set up and freed in one place, with its messages sent to /dev/null (errors surface as ok()).
#pragma once

#include <cstdio>
#include <string>
#include <vector>

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

namespace visgrasp::internal {

class Qhull {
 public:
  /// `coords` holds the points one after another (size = dim * count); qhull may reorder it.
  Qhull(int dim, std::vector<coordT>& coords, const char* options) : qh_(&qh_qh_) {
    qh_zero(qh_, nullptr);
    devnull_ = std::fopen("/dev/null", "w");
    std::string cmd = std::string("qhull ") + options;
    exitcode_ = qh_new_qhull(qh_, dim, static_cast<int>(coords.size() / static_cast<size_t>(dim)),
                             coords.data(), False, cmd.data(), nullptr, devnull_);
  }
  ~Qhull() {
    qh_freeqhull(qh_, !qh_ALL);
    int curlong = 0, totlong = 0;
    qh_memfreeshort(qh_, &curlong, &totlong);
    if (devnull_ != nullptr) std::fclose(devnull_);
  }
  Qhull(const Qhull&) = delete;
  Qhull& operator=(const Qhull&) = delete;
  bool ok() const { return exitcode_ == 0; }
  qhT* qh() { return qh_; }

 private:
  qhT qh_qh_;
  qhT* qh_;
  FILE* devnull_ = nullptr;
  int exitcode_ = 1;
};

}  // namespace visgrasp::internal
