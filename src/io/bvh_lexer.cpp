#include "bvh_lexer.h"

#include <charconv>
#include <cstdio>

#include "funphase/core/error.h"

namespace funphase::io::detail {

BvhLexer::BvhLexer(std::string_view text, const std::string& source)
    : pos_(text.data()), end_(text.data() + text.size()), source_(source) {}

void BvhLexer::fail(int64_t line, const std::string& problem) const { throw InputError(source_, line, problem); }

Token BvhLexer::next() {
  if (has_peeked_) {
    has_peeked_ = false;
    return peeked_;
  }
  return scan();
}

const Token& BvhLexer::peek() {
  if (!has_peeked_) {
    peeked_ = scan();
    has_peeked_ = true;
  }
  return peeked_;
}

Token BvhLexer::scan() {
  while (pos_ < end_ && is_blank(*pos_)) {
    if (*pos_ == '\n') ++line_;
    ++pos_;
  }
  Token token;
  token.line = line_;
  if (pos_ == end_) return token;
  const char* start = pos_;
  if (*pos_ == '{' || *pos_ == '}') {
    ++pos_;
  } else {
    while (pos_ < end_ && !is_blank(*pos_) && *pos_ != '{' && *pos_ != '}') {
      // Control bytes never occur in BVH text; stopping here keeps a binary
      // file from being reported as a string of odd keywords.
      unsigned char c = static_cast<unsigned char>(*pos_);
      if (c < 0x20 || c == 0x7f) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", c);
        fail(line_, std::string("binary content: byte ") + hex + " is not BVH text");
      }
      ++pos_;
    }
  }
  token.text = std::string_view(start, static_cast<size_t>(pos_ - start));
  return token;
}

std::string quoted(std::string_view token) {
  std::string out = "'";
  size_t shown = 0;
  for (char ch : token) {
    if (shown == 24) {
      out += "...";
      break;
    }
    unsigned char c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7f) {
      out += ch;
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
    ++shown;
  }
  return out + "'";
}

bool parse_double(std::string_view token, double& value) {
  const char* first = token.data();
  const char* last = first + token.size();
  // from_chars rejects '+', which some exporters write; "+-1" stays invalid.
  if (first < last && *first == '+' && first + 1 < last && first[1] != '-') ++first;
  auto [ptr, ec] = std::from_chars(first, last, value);
  return ec == std::errc() && ptr == last && first < last;
}

bool parse_int64(std::string_view token, int64_t& value) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first < last && *first == '+' && first + 1 < last && first[1] != '-') ++first;
  auto [ptr, ec] = std::from_chars(first, last, value);
  return ec == std::errc() && ptr == last && first < last;
}

}  // namespace funphase::io::detail
