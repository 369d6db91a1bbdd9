funphase_add_test(viz_test
  SOURCES viz_test.cpp
  DEPENDS funphase_viz funphase_data)
# The test talks to the server with httplib's client.
target_link_libraries(viz_test PRIVATE PkgConfig::HTTPLIB)

# The browser test: playwright-core (web/node_modules) drives Debian's
# chromium on the page `funphase view` serves. Exit 77 = skipped (chromium,
# node or playwright-core missing; the output says which), never a silent pass.
# viz_bvh_prepare: the page's BVH preparation with three's BVHLoader in node
# alone (runs where chromium is missing).
find_program(FUNPHASE_NODE node)
if(FUNPHASE_NODE)
  add_test(NAME viz_browser
    COMMAND ${FUNPHASE_NODE} ${PROJECT_SOURCE_DIR}/web/test/viewer_test.mjs $<TARGET_FILE:funphase>
            ${CMAKE_CURRENT_BINARY_DIR}/browser_out ${FUNPHASE_SHARED_DATA})
  add_test(NAME viz_bvh_prepare COMMAND ${FUNPHASE_NODE} ${PROJECT_SOURCE_DIR}/web/test/bvh_prepare_test.mjs)
else()
  foreach(name viz_browser viz_bvh_prepare)
    add_test(NAME ${name} COMMAND sh -c "echo 'SKIPPED: node not found (install nodejs: scripts/setup.sh)'; exit 77")
  endforeach()
endif()
set_tests_properties(viz_browser PROPERTIES SKIP_RETURN_CODE 77 LABELS browser TIMEOUT 300)
set_tests_properties(viz_bvh_prepare PROPERTIES SKIP_RETURN_CODE 77 LABELS unit TIMEOUT 60)
