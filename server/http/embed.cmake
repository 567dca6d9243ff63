# Embeds the browser view's files (server/http/assets) into a C++ source: cmake -DSRC=DIR
# -DOUT=FILE -P embed.cmake. Each file becomes a byte string; assets.h looks them up by URL.
set(ASSETS
  "/static/app.js|text/javascript|app.js"
  "/static/app.css|text/css|app.css"
  "/static/uPlot.iife.min.js|text/javascript|vendor/uplot-1.6.30/uPlot.iife.min.js"
  "/static/uPlot.min.css|text/css|vendor/uplot-1.6.30/uPlot.min.css"
  "/static/uPlot.LICENSE.txt|text/plain|vendor/uplot-1.6.30/LICENSE"
  "page:jobs|text/html|jobs.html"
  "page:job|text/html|job.html"
  "page:campaign|text/html|campaign.html"
  "page:login|text/html|login.html")
set(code "// Generated from server/http/assets by server/http/embed.cmake. Do not edit.\n")
string(APPEND code "#include \"server/http/assets.h\"\n\nnamespace triax::server {\nnamespace {\n")
set(table "")
set(i 0)
foreach(entry IN LISTS ASSETS)
  string(REPLACE "|" ";" parts "${entry}")
  list(GET parts 0 url)
  list(GET parts 1 type)
  list(GET parts 2 rel)
  file(READ "${SRC}/${rel}" hex HEX)
  string(LENGTH "${hex}" n)
  math(EXPR bytes "${n} / 2")
  string(REGEX REPLACE "([0-9a-f][0-9a-f])" "\\\\x\\1" esc "${hex}")
  string(APPEND code "const char kAsset${i}[] = \"${esc}\";\n")
  string(APPEND table "    {\"${url}\", \"${type}; charset=utf-8\", std::string_view(kAsset${i}, ${bytes})},\n")
  math(EXPR i "${i} + 1")
endforeach()
string(APPEND code "const Asset kAssets[] = {\n${table}};\n}  // namespace\n\n")
string(APPEND code "const Asset* FindAsset(std::string_view url) {\n")
string(APPEND code "  for (const Asset& a : kAssets)\n    if (a.url == url) return &a;\n  return nullptr;\n}\n\n")
string(APPEND code "}  // namespace triax::server\n")
file(WRITE "${OUT}.tmp" "${code}")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
