# The dashboard bundle (docs/dashboard.md): `npm ci` when node_modules is missing or
# package-lock.json changed, then `node build.mjs` (esbuild) when web/src changed, into
# web/dist, which isac-twin --http serves at /. Without node and npm the C++ builds alone and
# the dashboard is missing (isac-twin answers / with a 404 saying how to build it).
find_program(ISAC_NODE node)
find_program(ISAC_NPM npm)
if(NOT ISAC_NODE OR NOT ISAC_NPM)
  message(WARNING "node or npm not found: the web dashboard (web/dist) is not built; "
                  "scripts/setup installs them (Debian's nodejs, npm)")
  return()
endif()

set(web_dir "${CMAKE_CURRENT_SOURCE_DIR}")
# npm ci writes node_modules/.package-lock.json: newer than package-lock.json once installed.
set(web_installed "${web_dir}/node_modules/.package-lock.json")
add_custom_command(
  OUTPUT "${web_installed}"
  COMMAND "${ISAC_NPM}" ci --no-audit --no-fund --loglevel=error
  DEPENDS "${web_dir}/package.json" "${web_dir}/package-lock.json"
  WORKING_DIRECTORY "${web_dir}"
  COMMENT "web: npm ci (web/package-lock.json)"
  VERBATIM)

file(GLOB_RECURSE web_sources CONFIGURE_DEPENDS "${web_dir}/src/*")
add_custom_command(
  OUTPUT "${ISAC_WEB_DIST_DIR}/index.html"
  COMMAND "${ISAC_NODE}" build.mjs --out "${ISAC_WEB_DIST_DIR}"
  DEPENDS ${web_sources} "${web_dir}/build.mjs" "${web_installed}"
  WORKING_DIRECTORY "${web_dir}"
  COMMENT "web: bundling the dashboard into web/dist"
  VERBATIM)
add_custom_target(web_dashboard ALL DEPENDS "${ISAC_WEB_DIST_DIR}/index.html")
