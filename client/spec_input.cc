#include "client/spec_input.h"

#include <google/protobuf/util/json_util.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "triaxial/spec_fields.h"

namespace triax::client {

Result<std::string> ReadTextFile(const std::string& path) {
  errno = 0;
  std::ifstream f(path);
  if (!f) {
    const int err = errno;
    return Status::InvalidArgument("cannot read " + path + ": " +
                                   (err ? std::strerror(err) : "cannot open"));
  }
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) return Status::InvalidArgument("cannot read " + path + ": " + std::strerror(errno));
  return ss.str();
}

Result<v1::JobSpec> LoadJobSpec(const std::string& file, const SpecSettings& sets) {
  v1::JobSpec spec;
  if (!file.empty()) {
    auto text = ReadTextFile(file);
    if (!text.ok()) return text.status();
    google::protobuf::util::JsonParseOptions opt;
    opt.ignore_unknown_fields = false;
    auto st = google::protobuf::util::JsonStringToMessage(*text, &spec, opt);
    if (!st.ok())
      return Status::InvalidArgument(file +
                                     " is not a valid job spec: " + std::string(st.message()));
  }
  for (const auto& [field, value] : sets)
    TRIAX_RETURN_IF_ERROR(protocol::SetSpecField(&spec, field, value));
  return spec;
}

}  // namespace triax::client
