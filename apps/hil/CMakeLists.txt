# The version and commit this hil was built from, refreshed at every build.
set(HIL_VERSION_CPP ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
add_custom_target(hil_version_file
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${HIL_VERSION_CPP} -DVERSION=${PROJECT_VERSION}
          -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${HIL_VERSION_CPP}
  COMMENT "hil version")

# The run verdict (docs/verdict.md): a library of its own so its rules are unit-tested (apps_test).
add_library(hil_verdict STATIC verdict.cpp)
target_include_directories(hil_verdict PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hil_verdict PUBLIC hil::emulator nlohmann_json::nlohmann_json PRIVATE fmt::fmt)

# Campaign plans and reports (docs/campaigns.md), with the provenance they record: a library so
# that plan expansion and the statistics are unit-tested (apps_test).
add_library(hil_campaign STATIC campaign_plan.cpp campaign_report.cpp provenance.cpp ${HIL_VERSION_CPP})
add_dependencies(hil_campaign hil_version_file)
target_include_directories(hil_campaign PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hil_campaign PUBLIC hil::emulator nlohmann_json::nlohmann_json PRIVATE fmt::fmt OpenSSL::Crypto)
# Where an installed hil finds its own files, relative to its folder (cmake/install.cmake): a
# build tree has them next to it instead (bin/, lib/).
file(RELATIVE_PATH HIL_REL_PRIVATE_LIBDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/hil-bridge)
file(RELATIVE_PATH HIL_REL_CONTROLLERDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBEXECDIR}/hil-bridge)
file(RELATIVE_PATH HIL_REL_SHAREDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/hil-bridge)
target_compile_definitions(hil_campaign PUBLIC HIL_REL_PRIVATE_LIBDIR="${HIL_REL_PRIVATE_LIBDIR}"
  HIL_REL_CONTROLLERDIR="${HIL_REL_CONTROLLERDIR}" HIL_REL_SHAREDIR="${HIL_REL_SHAREDIR}")

# The run report (docs/see-a-run.md): a library so that what it reads from a run directory is
# unit-tested (apps_test); the scripts and styles it inlines are built into hil alone.
add_library(hil_report STATIC report.cpp)
target_include_directories(hil_report PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hil_report PUBLIC hil::emulator nlohmann_json::nlohmann_json PRIVATE fmt::fmt)

# report.html's plotting library, uPlot, comes from npm (web/package-lock.json), installed into
# the build tree by `npm ci`; it, the page's own script and styles (apps/hil/web/) are inlined
# into hil as string literals. Without npm the build goes on and `hil report` says why it cannot.
set(HIL_WEB_DIR ${PROJECT_BINARY_DIR}/web)
set(HIL_REPORT_ASSETS_CPP ${CMAKE_CURRENT_BINARY_DIR}/report_assets.cpp)
set(HIL_PAGE_JS ${CMAKE_CURRENT_SOURCE_DIR}/web/report.js)
set(HIL_PAGE_CSS ${CMAKE_CURRENT_SOURCE_DIR}/web/report.css)
set(HIL_CAMPAIGN_JS ${CMAKE_CURRENT_SOURCE_DIR}/web/campaign.js)
set(HIL_COMMON_JS ${CMAKE_CURRENT_SOURCE_DIR}/web/common.js)
find_program(HIL_NPM npm)
if(HIL_NPM)
  set(HIL_UPLOT_JS ${HIL_WEB_DIR}/node_modules/uplot/dist/uPlot.iife.min.js)
  set(HIL_UPLOT_CSS ${HIL_WEB_DIR}/node_modules/uplot/dist/uPlot.min.css)
  file(MAKE_DIRECTORY ${HIL_WEB_DIR})
  add_custom_command(OUTPUT ${HIL_UPLOT_JS} ${HIL_UPLOT_CSS}
    COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/web/package.json
            ${PROJECT_SOURCE_DIR}/web/package-lock.json ${HIL_WEB_DIR}
    COMMAND ${HIL_NPM} ci --no-audit --no-fund --loglevel=error
    COMMAND ${CMAKE_COMMAND} -E touch ${HIL_UPLOT_JS} ${HIL_UPLOT_CSS}
    WORKING_DIRECTORY ${HIL_WEB_DIR}
    DEPENDS ${PROJECT_SOURCE_DIR}/web/package.json ${PROJECT_SOURCE_DIR}/web/package-lock.json
    COMMENT "npm ci in ${HIL_WEB_DIR} (web/package-lock.json: uPlot; playwright-core, @foxglove/ws-protocol, ws and dockerfile-utils for the tests)")
else()
  message(WARNING "npm not found: hil report will refuse to write reports (scripts/setup.sh "
                  "installs nodejs and npm)")
  set(HIL_UPLOT_JS "")
  set(HIL_UPLOT_CSS "")
endif()
add_custom_command(OUTPUT ${HIL_REPORT_ASSETS_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${HIL_REPORT_ASSETS_CPP} -DPLOT_JS=${HIL_UPLOT_JS}
          -DPLOT_CSS=${HIL_UPLOT_CSS} -DPAGE_JS=${HIL_PAGE_JS} -DPAGE_CSS=${HIL_PAGE_CSS}
          -DCAMPAIGN_JS=${HIL_CAMPAIGN_JS} -DCOMMON_JS=${HIL_COMMON_JS}
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${HIL_UPLOT_JS} ${HIL_UPLOT_CSS} ${HIL_PAGE_JS} ${HIL_PAGE_CSS} ${HIL_CAMPAIGN_JS}
          ${HIL_COMMON_JS}
          ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  COMMENT "report.html assets")

add_executable(hil main.cpp run.cpp serve.cpp inspect.cpp margin.cpp run_dir.cpp campaign.cpp campaign_worker.cpp campaign_export.cpp
  pcap_decode.cpp ${HIL_REPORT_ASSETS_CPP})
target_link_libraries(hil PRIVATE hil_report hil_campaign hil_verdict hil_seccomp hil::server hil::bridge_transport CLI11::CLI11 spdlog::spdlog fmt::fmt
  nlohmann_json::nlohmann_json OpenSSL::Crypto)
target_include_directories(hil PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(hil PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
# Every symbol bound at start: a campaign's runs are forks of one executor, and each would
# otherwise resolve the same lazy PLT entries again (bench/campaign_bench.py).
target_link_options(hil PRIVATE -Wl,-z,now)
add_dependencies(hil hil_preload hil_nidaqmx)
