#pragma once
// SIGINT/SIGTERM recorded instead of ending the process (host/cli/interrupt.cpp);
// interrupt_signal() is the signal caught, 0 if none.

namespace tvray {

void catch_interrupts();
int interrupt_signal();

}  // namespace tvray
