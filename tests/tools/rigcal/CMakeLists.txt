rigcal_test(tools_rigcal_test SOURCES command_test.cpp LINKS rigcal_cli rigcal_daemon)
