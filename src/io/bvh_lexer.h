// Tokens of BVH text without copying: a token is a run of non-blank bytes, or
// a single '{' / '}'. Tracks the 1-based line of every token so errors can
// name it. Internal to the io module.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace funphase::io::detail {

struct Token {
  std::string_view text;  // empty at the end of input
  int64_t line = 0;       // 1-based line where the token starts
  bool at_end() const { return text.empty(); }
};

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

class BvhLexer {
 public:
  // `text` must outlive the lexer; `source` names the input in errors.
  BvhLexer(std::string_view text, const std::string& source);

  Token next();
  const Token& peek();
  // Line of the read position (after the last consumed token).
  int64_t line() const { return line_; }
  // The unread text; only meaningful while nothing is peeked.
  std::string_view rest() const { return std::string_view(pos_, static_cast<size_t>(end_ - pos_)); }
  const std::string& source() const { return source_; }

  // Throws InputError("<source>:<line>: <problem>").
  [[noreturn]] void fail(int64_t line, const std::string& problem) const;

 private:
  Token scan();

  const char* pos_;
  const char* end_;
  int64_t line_ = 1;
  const std::string& source_;
  Token peeked_;
  bool has_peeked_ = false;
};

// A token quoted for an error message: printable ASCII kept, other bytes as
// \xNN, cut to about 24 characters.
std::string quoted(std::string_view token);

// Whole-token number parsing (a leading '+' is allowed). False if the token is
// not entirely a number or is out of the type's range; non-finite doubles
// ("nan", "inf") parse and are left to the caller to reject.
bool parse_double(std::string_view token, double& value);
bool parse_int64(std::string_view token, int64_t& value);

}  // namespace funphase::io::detail
