#include "triax/v1/json.h"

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

}  // namespace triax::v1
