#pragma once
// Untrusted text (header fields, file names, JSON strings, other libraries'
// messages) made safe to quote in a one-line error message.
#include <string>
#include <string_view>

namespace tvray {

// `text` as one line of valid UTF-8: \n, \r and \t as those two characters,
// other control characters (C0, DEL, C1) and every byte that is not part of
// valid UTF-8 as \xNN. Everything else, backslashes included, is unchanged,
// so the result of printable_text is its own printable_text: messages that
// quote already escaped text can be escaped again without doubling.
std::string printable_text(std::string_view text);

}  // namespace tvray
