// Running gnuplot safely on scripts built from stored (untrusted) strings: job names, ids,
// campaign titles, column names and the user's output path.
//
// gnuplot executes backquoted text and `system(...)`, expands @macros and ends a command at a
// newline, but inside a single-quoted string only '' (a literal quote) is special: no
// backquote, macro or backslash processing. GnuplotQuote is therefore the only way a stored
// string enters a script, and a title drawn in an enhanced terminal also takes `noenhanced`
// so that markup in it is printed as written. gnuplot itself runs without a shell
// (posix_spawnp with an argument vector).
//
// Thread safety: GnuplotQuote is pure; RunGnuplot uses a temporary directory of its own.
#pragma once

#include <string>
#include <string_view>

#include "core/status.h"

namespace triax::client {

// `s` as a gnuplot single-quoted string: ' doubled, every control character (below 0x20,
// and 0x7f) replaced by a space, so the string cannot end the line or the quote.
std::string GnuplotQuote(std::string_view s);

// Writes `script` to a new $TMPDIR/triax-gnuplot-XXXXXX directory (TMPDIR unset: /tmp) and runs
// `gnuplot SCRIPT` there, without a shell; the directory is removed on every path. `output` (the
// file the script writes, named by the flag `flag`) is created first so that a path that cannot be
// written is reported with its cause ("--plot: nodir/x.png: No such file or directory")
// rather than as a gnuplot failure; it is removed again when gnuplot fails.
// InvalidArgument for such an output, FailedPrecondition when gnuplot is not installed,
// Internal with gnuplot's own message (at most 2000 characters) when it fails.
Status RunGnuplot(const std::string& script, const std::string& output, const std::string& flag);

}  // namespace triax::client
