cmake_minimum_required(VERSION 3.18)
project(pinid LANGUAGES NONE)
# The Pinocchio-CasADi bridge extension is added here (see issue on the bridge).
