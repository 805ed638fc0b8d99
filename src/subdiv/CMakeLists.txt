# placeholder until the module lands
add_library(cagemark_subdiv INTERFACE)
