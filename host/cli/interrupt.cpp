// SIGINT and SIGTERM during `tvray render`: the handler only records the
// signal; the step pipeline asks between frames and between the row bands
// of a large frame (PipelineOptions::stop_requested), so a frame of one
// band is finished and written, a frame stopped between its bands is
// dropped (nothing of it written), and the run ends with status
// 128 + signal. The core installs no handler.
#include <csignal>

#include "host/cli/interrupt.hpp"

namespace tvray {
namespace {

volatile std::sig_atomic_t g_signal = 0;

extern "C" void record_signal(int sig) { g_signal = sig; }

}  // namespace

void catch_interrupts() {
  struct sigaction action {};
  action.sa_handler = record_signal;
  sigemptyset(&action.sa_mask);
  // SA_RESETHAND: a second Ctrl-C ends the run at once (images are renamed
  // into place whole, so even that leaves no half-written frame).
  // SA_RESTART: file writes and waits in flight carry on.
  action.sa_flags = SA_RESTART | SA_RESETHAND;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int interrupt_signal() { return g_signal; }

}  // namespace tvray
