/* The co-simulation interface shared by every FMU that ncs ships, in the FMI version the build
   chose (FMI_VERSION, written into the generated vars.h): fmi2.c for FMI 2.0, fmi3.c for FMI 3.0.
   Both map their API onto core.c, so the two FMUs of one model.c run the same arithmetic.

   A model file includes the generated "vars.h" (value references, causality, names and start
   values, written by the build from the model's modelDescription.xml, so that the XML is the
   one place they are declared), defines NSTATES and three functions, and then includes this
   file:

     model_start(r, x)             the initial state from the parameters
     model_derivatives(r, x, dx)   dx = f(x; inputs and parameters in r); returns NULL, or why
                                   the state left the model's domain
     model_outputs(r, x)           write the outputs into r from the state */

#if FMI_VERSION == 3
#include "fmi3.c"
#elif FMI_VERSION == 2
#include "fmi2.c"
#else
#error "vars.h must define FMI_VERSION as 2 or 3"
#endif
