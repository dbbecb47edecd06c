// Number and path formatting shared by the table, CSV and report writers.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace sadfor::app {

/// v with `prec` digits after the point ("%.*f"), for tables.
std::string fixed(double v, int prec);
/// A fraction as a percentage with one decimal and its sign: 0.0123 -> "1.2 %".
std::string percent(double fraction);
/// v with 10 significant digits ("%.10g"), for CSV files.
std::string num(double v);
/// v in the shortest decimal form that reads back to the same double (std::to_chars), for
/// messages that quote an input value and for lossless CSV columns.
std::string shortest(double v);
/// The length of the well-formed UTF-8 sequence that starts at s[i] (1 for ASCII), or 0 when the
/// byte there starts none (a stray continuation byte, a truncated, overlong or surrogate sequence,
/// a code point above U+10FFFF).
std::size_t utf8_sequence_length(std::string_view s, std::size_t i);
/// The one escaping of a user's text in messages: every control byte (NUL, ESC, DEL, line breaks
/// unless keep_newlines) and every byte that is not part of well-formed UTF-8 becomes a \xNN
/// escape; valid UTF-8 text passes unchanged. The result is valid UTF-8 and cannot drive a terminal.
std::string escaped_text(std::string_view text, bool keep_newlines = false);
/// A message made safe for one terminal line: escaped_text, so nothing in user input can cut the
/// message short, drive the terminal or reach it as invalid UTF-8, and a message longer than
/// max_bytes keeps its start and its end (the rule) around a "[... N bytes ...]".
std::string message_line(std::string_view message, std::size_t max_bytes = 2000);
/// s as one CSV text field, the one quoting of every CSV output: in double quotes with inner quotes
/// doubled (RFC 4180), line breaks as spaces, so a name with a comma keeps the columns and every
/// record stays on one line.
std::string csv_field(const std::string& s);
/// printf into a string, for summary lines that a caller prints.
std::string formatted(const char* format, ...) __attribute__((format(printf, 1, 2)));
/// dir/name as a string.
std::string path_in(const std::string& dir, const std::string& name);

}  // namespace sadfor::app
