//! OBJ/MTL import (tobj).
