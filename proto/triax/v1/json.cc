#include "triax/v1/json.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace triax::v1 {

google::protobuf::util::JsonPrintOptions JsonOptions() {
  google::protobuf::util::JsonPrintOptions opt;
  opt.preserve_proto_field_names = true;
  opt.always_print_primitive_fields = true;
  opt.always_print_enums_as_ints = false;
  opt.add_whitespace = false;
  return opt;
}

std::string ToJson(const google::protobuf::Message& m) {
  std::string out;
  // Fails only for Any with an unknown type, which triax never uses.
  (void)google::protobuf::util::MessageToJsonString(m, &out, JsonOptions());
  return out;
}

namespace {

// A JSON walker that knows only where it is: the key path of each value, numbers checked
// against the range of a double. Stops (false) at the first overflowing number or at text
// that is not JSON.
class Walker {
 public:
  explicit Walker(const std::string& t) : t_(t) {}

  bool Find(std::string* path, std::string* token) {
    (void)Value();
    if (!bad_) return false;
    *path = bad_path_;
    *token = bad_token_;
    return true;
  }

 private:
  void Space() {
    while (i_ < t_.size() && std::strchr(" \t\r\n", t_[i_]) && t_[i_] != '\0') ++i_;
  }
  bool String(std::string* out) {
    if (i_ >= t_.size() || t_[i_] != '"') return false;
    for (++i_; i_ < t_.size(); ++i_) {
      if (t_[i_] == '\\') {
        if (++i_ >= t_.size()) return false;
        if (out) out->push_back(t_[i_]);  // a key's escapes kept as their letter: enough to name it
      } else if (t_[i_] == '"') {
        ++i_;
        return true;
      } else if (out) {
        out->push_back(t_[i_]);
      }
    }
    return false;
  }
  std::string Path() const {
    std::string p;
    for (const std::string& part : path_) {
      if (!p.empty() && part[0] != '[') p += '.';
      p += part;
    }
    return p;
  }
  // false: stop (bad_ set, or not JSON).
  bool Value() {
    if (++depth_ > 200) return false;
    Space();
    if (i_ >= t_.size()) return false;
    bool ok = true;
    const char c = t_[i_];
    if (c == '{') {
      ++i_;
      Space();
      if (i_ < t_.size() && t_[i_] == '}') {
        ++i_;
      } else {
        for (;;) {
          Space();
          std::string key;
          if (!String(&key)) return false;
          Space();
          if (i_ >= t_.size() || t_[i_] != ':') return false;
          ++i_;
          path_.push_back(key);
          ok = Value();
          path_.pop_back();
          if (!ok) return false;
          Space();
          if (i_ < t_.size() && t_[i_] == ',') {
            ++i_;
            continue;
          }
          if (i_ < t_.size() && t_[i_] == '}') {
            ++i_;
            break;
          }
          return false;
        }
      }
    } else if (c == '[') {
      ++i_;
      Space();
      if (i_ < t_.size() && t_[i_] == ']') {
        ++i_;
      } else {
        for (int k = 0;; ++k) {
          std::string index = std::to_string(k);  // (not "[" + ...: GCC 12 -Wrestrict)
          index.insert(index.begin(), '[');
          index.push_back(']');
          path_.push_back(std::move(index));
          ok = Value();
          path_.pop_back();
          if (!ok) return false;
          Space();
          if (i_ < t_.size() && t_[i_] == ',') {
            ++i_;
            continue;
          }
          if (i_ < t_.size() && t_[i_] == ']') {
            ++i_;
            break;
          }
          return false;
        }
      }
    } else if (c == '"') {
      ok = String(nullptr);
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      const size_t start = i_;
      while (i_ < t_.size() && std::strchr("+-.eE0123456789", t_[i_]) && t_[i_] != '\0') ++i_;
      const std::string token = t_.substr(start, i_ - start);
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      if (errno == ERANGE && std::isinf(v)) {
        bad_ = true;
        bad_path_ = Path();
        bad_token_ = token;
        return false;
      }
    } else {
      while (i_ < t_.size() && std::isalpha(static_cast<unsigned char>(t_[i_]))) ++i_;  // literals
    }
    --depth_;
    return ok;
  }

  const std::string& t_;
  size_t i_ = 0;
  int depth_ = 0;
  std::vector<std::string> path_;
  bool bad_ = false;
  std::string bad_path_, bad_token_;
};

}  // namespace

bool FindOverflowingNumber(const std::string& text, std::string* path, std::string* token) {
  return Walker(text).Find(path, token);
}

std::string FromJson(const std::string& text, google::protobuf::Message* m) {
  m->Clear();
  google::protobuf::util::JsonParseOptions opt;
  opt.ignore_unknown_fields = false;
  const auto st = google::protobuf::util::JsonStringToMessage(text, m, opt);
  if (st.ok()) return "";
  std::string path, token;
  if (FindOverflowingNumber(text, &path, &token))
    return (path.empty() ? std::string("the document") : path) + ": " + token +
           " is outside the range of a double";
  return std::string(st.message());
}

}  // namespace triax::v1
