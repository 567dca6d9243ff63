// The browser view's files, embedded at build time (embed.cmake): pages ("page:jobs",
// "page:job", "page:campaign", "page:login") and /static/... (app.js, app.css, uPlot 1.6.30
// from npm with its MIT licence). The daemon needs no file and no network beyond itself.
#pragma once

#include <string_view>

namespace triax::server {

struct Asset {
  std::string_view url;
  std::string_view content_type;
  std::string_view body;
};

// nullptr when there is no such asset.
const Asset* FindAsset(std::string_view url);

}  // namespace triax::server
