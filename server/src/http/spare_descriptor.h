// A descriptor held in reserve for the moment a process has none left: a listener out of
// descriptors cannot accept, so the client waiting in its backlog is never answered and the
// listener stays readable (a loop that retries spins a core). Giving up the spare for one accept
// lets the server answer that client 503 and close it, then take the spare again.
//
//   spare.Release();  int fd = accept4(listener, ...);  /* answer, close */  spare.Take();
#ifndef COVPLAN_SERVER_HTTP_SPARE_DESCRIPTOR_H_
#define COVPLAN_SERVER_HTTP_SPARE_DESCRIPTOR_H_

#include <fcntl.h>
#include <unistd.h>

namespace covplan::http_internal {

// A descriptor kept open on /dev/null, to be given up for one accept when none is left.
class SpareDescriptor final {
 public:
  SpareDescriptor() { Take(); }
  ~SpareDescriptor() { Release(); }
  SpareDescriptor(const SpareDescriptor&) = delete;
  SpareDescriptor& operator=(const SpareDescriptor&) = delete;
  void Take() {
    if (fd_ < 0) fd_ = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  }
  void Release() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

}  // namespace covplan::http_internal

#endif  // COVPLAN_SERVER_HTTP_SPARE_DESCRIPTOR_H_
