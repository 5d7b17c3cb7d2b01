/*
 * python_api.h - the part of CPython's C API the front uses, declared here, bound at run time.
 *
 * The front is built without Python's headers and linked to no libpython: every function below
 * is looked up with dlsym in the libpython the front loads (python.c), or in the process when a
 * Python host runs one already.  All of them are in CPython's stable ABI (PEP 384) and exported
 * by every CPython from 3.9 to 3.13, with the same signatures, so one binary serves them all.
 * Objects are opaque; references are counted with Py_IncRef and Py_DecRef, the functions the
 * stable ABI provides for that.
 */
#ifndef PYTHON_API_H
#define PYTHON_API_H

#include <stddef.h>
#include <sys/types.h>
#include <wchar.h>

typedef struct python_object PyObject; /* opaque */
typedef ssize_t Py_ssize_t;
typedef int PyGILState_STATE; /* an enum in CPython: int-sized */

#define PY_FILE_INPUT 257 /* Py_file_input of CPython's compile.h, the same in 3.9 to 3.13 */

/* X(name, return type, parameters): one line per function */
#define PYTHON_FUNCTIONS(X) \
    X(Py_IsInitialized, int, (void)) \
    X(Py_InitializeEx, void, (int)) \
    X(Py_SetProgramName, void, (const wchar_t *)) \
    X(Py_SetPythonHome, void, (const wchar_t *)) \
    X(Py_DecodeLocale, wchar_t *, (const char *, size_t *)) \
    X(Py_GetVersion, const char *, (void)) \
    X(PyEval_SaveThread, void *, (void)) \
    X(PyGILState_Ensure, PyGILState_STATE, (void)) \
    X(PyGILState_Release, void, (PyGILState_STATE)) \
    X(Py_CompileString, PyObject *, (const char *, const char *, int)) \
    X(PyEval_EvalCode, PyObject *, (PyObject *, PyObject *, PyObject *)) \
    X(PyEval_GetBuiltins, PyObject *, (void)) \
    X(PyDict_New, PyObject *, (void)) \
    X(PyDict_SetItemString, int, (PyObject *, const char *, PyObject *)) \
    X(PyDict_GetItemString, PyObject *, (PyObject *, const char *)) \
    X(PyObject_GetAttrString, PyObject *, (PyObject *, const char *)) \
    X(PyObject_SetAttrString, int, (PyObject *, const char *, PyObject *)) \
    X(PyImport_ImportModule, PyObject *, (const char *)) \
    X(PyObject_CallObject, PyObject *, (PyObject *, PyObject *)) \
    X(PyTuple_New, PyObject *, (Py_ssize_t)) \
    X(PyTuple_SetItem, int, (PyObject *, Py_ssize_t, PyObject *)) \
    X(PyTuple_GetItem, PyObject *, (PyObject *, Py_ssize_t)) \
    X(PyTuple_Size, Py_ssize_t, (PyObject *)) \
    X(PyList_New, PyObject *, (Py_ssize_t)) \
    X(PyList_SetItem, int, (PyObject *, Py_ssize_t, PyObject *)) \
    X(PyList_GetItem, PyObject *, (PyObject *, Py_ssize_t)) \
    X(PyList_Size, Py_ssize_t, (PyObject *)) \
    X(PyLong_FromLong, PyObject *, (long)) \
    X(PyLong_AsLong, long, (PyObject *)) \
    X(PyFloat_FromDouble, PyObject *, (double)) \
    X(PyFloat_AsDouble, double, (PyObject *)) \
    X(PyBool_FromLong, PyObject *, (long)) \
    X(PyObject_IsTrue, int, (PyObject *)) \
    X(PyUnicode_FromString, PyObject *, (const char *)) \
    X(PyUnicode_DecodeFSDefault, PyObject *, (const char *)) \
    X(PyUnicode_AsUTF8String, PyObject *, (PyObject *)) \
    X(PyBytes_FromStringAndSize, PyObject *, (const char *, Py_ssize_t)) \
    X(PyBytes_AsString, char *, (PyObject *)) \
    X(PyBytes_Size, Py_ssize_t, (PyObject *)) \
    X(PyErr_Occurred, PyObject *, (void)) \
    X(PyErr_Fetch, void, (PyObject **, PyObject **, PyObject **)) \
    X(PyErr_Clear, void, (void)) \
    X(PyObject_Str, PyObject *, (PyObject *)) \
    X(Py_IncRef, void, (PyObject *)) \
    X(Py_DecRef, void, (PyObject *))

#define PYTHON_POINTER(name, result, parameters) result (*name) parameters;
typedef struct {
    PYTHON_FUNCTIONS(PYTHON_POINTER)
} python_api;
#undef PYTHON_POINTER

#endif
