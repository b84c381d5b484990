#pragma once
// The warnings about a command's inputs that the core collects and the CLI
// prints: sidecar keys tvray does not read, transfer-function keys it does
// not use.
#include "tvray/base/transfer_function.hpp"
#include "tvray/volume/sidecar_hints.hpp"

namespace tvray {

// One `tvray: warning:` line per sidecar with unread keys and per TF warning.
void print_input_warnings(const SidecarHints& hints, const TransferFunction& tf);

}  // namespace tvray
