# placeholder until the module lands
add_library(cagemark_registration INTERFACE)
