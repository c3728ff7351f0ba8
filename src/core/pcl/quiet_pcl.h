#pragma once
// Internal, PCL-facing units only. PCL reports problems by printing to the
// console; the library must never print (its errors are typed throws), so
// every call into PCL runs under this guard.
#include <pcl/console/print.h>

namespace cloudsdf::detail {

/// Lowers PCL's console verbosity for its lifetime and restores it after.
/// The level is process-global in PCL: guards used from several threads at
/// once may restore out of order and leave PCL quiet, which is harmless here.
class QuietPcl {
public:
    QuietPcl() : saved_(pcl::console::getVerbosityLevel()) {
        pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    }
    ~QuietPcl() { pcl::console::setVerbosityLevel(saved_); }
    QuietPcl(const QuietPcl&) = delete;
    QuietPcl& operator=(const QuietPcl&) = delete;

private:
    pcl::console::VERBOSITY_LEVEL saved_;
};

}  // namespace cloudsdf::detail
