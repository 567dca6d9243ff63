#include "client/spec_input.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "triax/v1/json.h"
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
    // The command line's rules: pressures with units (no bare number below 1 kPa), enum
    // values as the flags spell them, proto names only, no trailing comma.
    if (Status ps = protocol::ApplySpecRulesInJson(&*text, v1::JobSpec::descriptor()); !ps.ok())
      return Status::InvalidArgument(file + ": " + ps.message());
    if (std::string err = v1::FromJson(*text, &spec); !err.empty())
      return Status::InvalidArgument(file + " is not a valid job spec: " + err);
  }
  for (const auto& [field, value] : sets) {
    Status st = protocol::SetSpecField(&spec, field, value);
    if (st.ok()) continue;
    // Name the flag as the command line spells it: "--seed: '-1' is not ...", from the
    // violation's field and description (data, not the message's text).
    const protocol::SpecField* f = protocol::FindSpecField(field);
    if (!f || st.violations().size() != 1 || st.violations()[0].field != f->path) return st;
    const std::string& flag = f->aliases.empty() ? f->flag : f->aliases.front();
    return Status::InvalidField("--" + flag, st.violations()[0].description);
  }
  return spec;
}

}  // namespace triax::client
