// Catch2 main for every test program: prints the OpenCL device the suite runs
// on and the random seed, so a failure report says where it happened.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include <cstdio>

#include "tvray/device/opencl.hpp"

int main(int argc, char** argv) {
  Catch::Session session;
  int rc = session.applyCommandLine(argc, argv);
  if (rc != 0) return rc;
#ifdef TVRAY_TEST_NO_DEVICE
  std::printf("tvray tests: host-side only (sanitizer build), no OpenCL device listed; seed %u\n",
              session.configData().rngSeed);
#else
  try {
    auto devices = tvray::list_devices();
    std::printf("tvray tests: %zu OpenCL device(s); first: %s / %s; seed %u\n", devices.size(),
                devices.empty() ? "-" : devices[0].platform.c_str(), devices.empty() ? "-" : devices[0].name.c_str(),
                session.configData().rngSeed);
  } catch (const std::exception& e) {
    std::printf("tvray tests: no OpenCL device (%s)\n", e.what());
  }
#endif
  return session.run();
}
